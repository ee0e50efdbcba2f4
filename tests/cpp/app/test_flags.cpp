// util::Flags: both value spellings, switches, repeated flags, fixed-size
// number lists, negative values and unknown flags; every error names the flag.
#include <gtest/gtest.h>

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "argv.hpp"
#include "armloop/util/flags.hpp"

namespace armloop::util {
namespace {

using app::testing::Argv;

// The message of the std::invalid_argument `f` throws ("" if none).
template <typename F>
std::string invalid_argument_of(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(Flags, ValueAsNextArgumentOrAfterEquals) {
  Argv a{"--rate", "250", "--duration=1.5", "--name", "x"};
  const Flags flags(a.argc(), a.argv());
  EXPECT_EQ(flags.number("rate", 0.0), 250.0);
  EXPECT_EQ(flags.number("duration", 0.0), 1.5);
  EXPECT_EQ(flags.text("name", ""), "x");
}

TEST(Flags, AbsentFlagsGiveTheirFallback) {
  Argv a{};
  const Flags flags(a.argc(), a.argv());
  EXPECT_FALSE(flags.has("rate"));
  EXPECT_EQ(flags.number("rate", 1000.0), 1000.0);
  EXPECT_EQ(flags.integer("ticks", 7), 7);
  EXPECT_EQ(flags.text("bus", "udp"), "udp");
  EXPECT_FALSE(flags.flag("mlockall"));
  EXPECT_TRUE(flags.all("trajectory").empty());
  EXPECT_EQ((flags.numbers<2>("gear", {3.0, 4.0})), (std::array<double, 2>{3.0, 4.0}));
}

TEST(Flags, EqualsKeepsTheRestOfTheValue) {
  Argv a{"--lcm-url=udpm://239.255.76.67:7667?ttl=0", "--empty="};
  const Flags flags(a.argc(), a.argv());
  EXPECT_EQ(flags.text("lcm-url", ""), "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(flags.text("empty", "fallback"), "");
}

TEST(Flags, SwitchesTakeNoValue) {
  Argv a{"--mlockall", "--rate", "10", "--no-autostart"};
  const Flags flags(a.argc(), a.argv());
  EXPECT_TRUE(flags.flag("mlockall")) << "a switch before another flag";
  EXPECT_TRUE(flags.flag("no-autostart")) << "a switch at the end";
  EXPECT_EQ(flags.number("rate", 0.0), 10.0);
}

TEST(Flags, SwitchGivenAValueIsAnError) {
  Argv a{"--mlockall=yes"};
  const Flags flags(a.argc(), a.argv());
  const std::string error = invalid_argument_of([&] { flags.flag("mlockall"); });
  EXPECT_TRUE(contains(error, "--mlockall takes no value")) << error;
}

TEST(Flags, ValueFlagWithoutAValueIsAnError) {
  Argv a{"--rate", "--duration", "2"};
  const Flags flags(a.argc(), a.argv());
  const std::string error = invalid_argument_of([&] { flags.number("rate", 0.0); });
  EXPECT_TRUE(contains(error, "--rate needs a value")) << error;
  EXPECT_EQ(flags.number("duration", 0.0), 2.0);
}

TEST(Flags, RepeatedFlagsKeepEveryValueAndTheLastWins) {
  Argv a{"--trajectory", "sines:1", "--trajectory=a.csv", "--rate", "100", "--rate", "200"};
  const Flags flags(a.argc(), a.argv());
  EXPECT_EQ(flags.all("trajectory"), (std::vector<std::string>{"sines:1", "a.csv"}));
  EXPECT_EQ(flags.text("trajectory", ""), "a.csv");
  EXPECT_EQ(flags.number("rate", 0.0), 200.0);
}

TEST(Flags, NegativeValuesAreValuesNotFlags) {
  Argv a{"--offset", "-0.5", "--cpu", "-1", "--zero", "-1.25,-2"};
  const Flags flags(a.argc(), a.argv());
  EXPECT_EQ(flags.number("offset", 0.0), -0.5);
  EXPECT_EQ(flags.integer("cpu", 0), -1);
  EXPECT_EQ((flags.numbers<2>("zero", {0, 0})), (std::array<double, 2>{-1.25, -2.0}));
}

TEST(Flags, NumberListOfTheRightLength) {
  Argv a{"--gear", "20,7.5"};
  const Flags flags(a.argc(), a.argv());
  EXPECT_EQ((flags.numbers<2>("gear", {1, 1})), (std::array<double, 2>{20.0, 7.5}));
}

TEST(Flags, NumberListOfTheWrongLengthNamesTheFlagAndTheCount) {
  for (const std::string value : {"20", "1,2,3", "", "1,"}) {
    Argv a{"--gear=" + value};
    const Flags flags(a.argc(), a.argv());
    const std::string error = invalid_argument_of([&] { flags.numbers<2>("gear", {1, 1}); });
    EXPECT_TRUE(contains(error, "--gear")) << value << ": " << error;
    EXPECT_TRUE(contains(error, "expected 2 comma-separated values")) << value << ": " << error;
  }
}

TEST(Flags, NumberListWithANonNumberNamesTheFlagAndTheValue) {
  for (const std::string value : {"1,x", ",1", "1,2x", "one,two"}) {
    Argv a{"--gear", value};
    const Flags flags(a.argc(), a.argv());
    const std::string error = invalid_argument_of([&] { flags.numbers<2>("gear", {1, 1}); });
    EXPECT_TRUE(contains(error, "--gear")) << value << ": " << error;
  }
  Argv a{"--gear", "1,x"};
  const Flags flags(a.argc(), a.argv());
  EXPECT_TRUE(contains(invalid_argument_of([&] { flags.numbers<2>("gear", {1, 1}); }),
                       "expected a number, got 'x'"));
}

TEST(Flags, BadNumbersNameTheFlagAndTheValue) {
  Argv a{"--rate", "fast", "--duration", "1.5s", "--cpu", "1.5"};
  const Flags flags(a.argc(), a.argv());
  EXPECT_EQ(invalid_argument_of([&] { flags.number("rate", 0.0); }), "--rate: expected a number, got 'fast'");
  EXPECT_EQ(invalid_argument_of([&] { flags.number("duration", 0.0); }),
            "--duration: expected a number, got '1.5s'");
  EXPECT_EQ(invalid_argument_of([&] { flags.integer("cpu", 0); }), "--cpu: expected an integer, got '1.5'");
}

TEST(Flags, EmptyValueIsNotANumber) {
  Argv a{"--rate="};
  const Flags flags(a.argc(), a.argv());
  EXPECT_EQ(invalid_argument_of([&] { flags.number("rate", 0.0); }), "--rate: expected a number, got ''");
}

TEST(Flags, RejectUnknownNamesTheFlagNobodyAskedFor) {
  Argv a{"--rate", "100", "--raet", "200"};
  const Flags flags(a.argc(), a.argv());
  flags.number("rate", 0.0);
  EXPECT_EQ(invalid_argument_of([&] { flags.reject_unknown(); }), "unknown flag --raet");
}

TEST(Flags, EveryAccessorMarksItsFlagAsKnown) {
  Argv a{"--a", "1", "--b", "x", "--c", "--d", "1,2", "--e", "3", "--f", "y", "--g", "z"};
  const Flags flags(a.argc(), a.argv());
  flags.number("a", 0);
  flags.text("b", "");
  flags.flag("c");
  flags.numbers<2>("d", {0, 0});
  flags.integer("e", 0);
  flags.all("f");
  flags.has("g");
  EXPECT_NO_THROW(flags.reject_unknown());
}

TEST(Flags, PositionalArgumentsAreRejected) {
  Argv a{"--rate", "100", "200"};
  EXPECT_EQ(invalid_argument_of([&] { Flags(a.argc(), a.argv()); }), "unexpected argument '200'");
  Argv single_dash{"-rate", "100"};
  EXPECT_EQ(invalid_argument_of([&] { Flags(single_dash.argc(), single_dash.argv()); }),
            "unexpected argument '-rate'");
}

}  // namespace
}  // namespace armloop::util
