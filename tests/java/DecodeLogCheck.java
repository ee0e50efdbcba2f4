// Decodes every event of an LCM log the way lcm-spy decodes live traffic,
// and says per channel how many events it could not.
//
// lcm-spy (lcm.spy.Spy.MySubscriber) reads the first 8 bytes of a message as
// the type fingerprint, looks the class up in lcm.spy.LCMTypeDatabase (built
// by lcm.util.ClassDiscoverer from every class on CLASSPATH and the JVM's
// class path that has an LCM_FINGERPRINT field) and constructs it from a
// DataInput. This program does exactly that, over a log written by
// lcm-logger, using the same LCMTypeDatabase class, so a channel it reports
// as decoded is one lcm-spy shows decoded. It is stricter in one way: a
// message that decodes but leaves bytes unread counts as failed (lcm-spy
// would show it, with whatever the leftover bytes were meant to be lost).
//
// Usage: java -cp lcm.jar:<types jar>:<this class> DecodeLogCheck LOG
// Prints one "types:" line with the fingerprints found, then per channel
//   channel=NAME events=N decoded=N unknown=N failed=N type=CLASS
// and exits 0 when every event of every channel decoded, 1 when some did
// not, 2 when the log cannot be read. LCM_SELF_TEST (the udpm transport's
// own probe, raw bytes) is skipped.

import java.io.ByteArrayOutputStream;
import java.io.DataInput;
import java.io.EOFException;
import java.io.IOException;
import java.io.PrintStream;
import java.util.Map;
import java.util.TreeMap;

import lcm.lcm.LCMDataInputStream;
import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;
import lcm.util.ClassDiscoverer;

public final class DecodeLogCheck {
    // LCM's udpm transport sends this raw probe when an LCM instance opens;
    // it is no message (lcm-spy lists it as unknown too), so it is not judged.
    private static final String LCM_SELF_TEST = "LCM_SELF_TEST";

    private static final class ChannelCount {
        long events;
        long decoded;
        long unknown;
        long failed;
        String type = "-";
        String firstError = null;
    }

    public static void main(String[] args) {
        if (args.length != 1) {
            System.err.println("usage: DecodeLogCheck LOG");
            System.exit(2);
        }
        // ClassDiscoverer prints a line for every class on lcm-spy's class path
        // it cannot load (optional Swing look-and-feels of jide/jchart2d);
        // those are counted, not shown.
        PrintStream stdout = System.out;
        ByteArrayOutputStream discovery = new ByteArrayOutputStream();
        System.setOut(new PrintStream(discovery, true));
        String typeLine;
        LCMTypeDatabase types;
        try {
            typeLine = typesLine();
            types = new LCMTypeDatabase();
        } finally {
            System.setOut(stdout);
        }
        // Two passes over the class path (typesLine and the database), one line per class each.
        long unloadable = discovery.toString().lines().filter(l -> l.startsWith("ClassDiscoverer:")).count() / 2;
        System.out.println(typeLine);
        System.out.printf("class path: %d classes not loadable (not LCM types)%n", unloadable);
        Map<String, ChannelCount> channels = new TreeMap<>();
        try {
            Log log = new Log(args[0], "r");
            try {
                while (true) {
                    Log.Event event;
                    try {
                        event = log.readNext();
                    } catch (EOFException end) {
                        break;
                    }
                    if (event.channel.equals(LCM_SELF_TEST)) {
                        continue;
                    }
                    decode(types, event, channels.computeIfAbsent(event.channel, k -> new ChannelCount()));
                }
            } finally {
                log.close();
            }
        } catch (IOException e) {
            System.err.println("DecodeLogCheck: cannot read " + args[0] + ": " + e);
            System.exit(2);
        }
        boolean allDecoded = !channels.isEmpty();
        for (Map.Entry<String, ChannelCount> entry : channels.entrySet()) {
            ChannelCount c = entry.getValue();
            System.out.printf("channel=%s events=%d decoded=%d unknown=%d failed=%d type=%s%n",
                              entry.getKey(), c.events, c.decoded, c.unknown, c.failed, c.type);
            if (c.firstError != null) {
                System.out.printf("  first failure on %s: %s%n", entry.getKey(), c.firstError);
            }
            allDecoded &= c.unknown == 0 && c.failed == 0;
        }
        if (channels.isEmpty()) {
            System.out.println("no events in " + args[0]);
        }
        System.exit(allDecoded ? 0 : 1);
    }

    // Same steps as lcm.spy.Spy.MySubscriber.messageReceived.
    private static void decode(LCMTypeDatabase types, Log.Event event, ChannelCount count) {
        ++count.events;
        LCMDataInputStream in = new LCMDataInputStream(event.data);
        long fingerprint;
        try {
            fingerprint = in.available() >= 8 ? in.readLong() : -1;
        } catch (IOException e) {
            fingerprint = -1;
        }
        in.reset();
        Class<?> cls = types.getClassByFingerprint(fingerprint);
        if (cls == null) {
            ++count.unknown;
            if (count.firstError == null) {
                count.firstError = String.format("no type with fingerprint %016x", fingerprint);
            }
            return;
        }
        count.type = cls.getName();
        try {
            cls.getConstructor(DataInput.class).newInstance(in);
            if (in.available() != 0) {
                throw new IOException(in.available() + " bytes left after decoding");
            }
            ++count.decoded;
        } catch (ReflectiveOperationException | IOException e) {
            ++count.failed;
            if (count.firstError == null) {
                Throwable cause = e.getCause() != null ? e.getCause() : e;
                count.firstError = cls.getName() + ": " + cause;
            }
        }
    }

    // The fingerprint table lcm-spy builds, listed so a log of the check
    // shows which types it knew (a jar with new types needs no change here).
    private static String typesLine() {
        Map<String, Long> found = new TreeMap<>();
        ClassDiscoverer.findClasses((jar, cls) -> {
            try {
                found.put(cls.getName(), cls.getField("LCM_FINGERPRINT").getLong(null));
            } catch (ReflectiveOperationException | RuntimeException e) {
                // not an LCM type
            }
        });
        StringBuilder line = new StringBuilder("types:");
        found.forEach((name, fingerprint) -> line.append(String.format(" %s=%016x", name, fingerprint)));
        return line.toString();
    }
}
