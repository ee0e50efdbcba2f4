#!/usr/bin/env python3
"""Writes asmc_reference.h: reference values of the ASMC for the firmware's
self-test (armloop_firmware --self-test), computed here from the model
equations, independently of the C++ core.

The equations are Patel et al. eq. (10)-(12) with the Slotine-Li two-link
model of eq. (29), as firmware/core/include/armloop/core/{asmc,twolink_model}.hpp
document them; this file re-derives them with plain floats (no Eigen, no
shared code), so a wrong sign, gain or term in the C++ -- or a compiler or
libm that computes them differently on the target -- shows as a mismatch.

Scenario: the paper's gains, tau_max (350, 150) N m as the anti-windup
limit, dt = 1 ms, STEPS steps of a smooth reference with a measured state
near it; from CLAMP_FROM on the measurement is offset by 0.5 rad so the
integral of S hits its clamp. Inputs are written to the header too, so
both sides start from the same doubles.

Usage (the build runs it): asmc_reference.py OUT.h
"""

from __future__ import annotations

import math
import sys

STEPS = 48
CLAMP_FROM = 32
DT = 1e-3
K = (400.0, 200.0)
GAMMA = (20000.0, 10000.0)
LAMBDA = (50.0, 50.0)
TAU_LIMIT = (350.0, 150.0)

# Slotine-Li parameters (TwoLinkParams::slotine_li()).
M1, L1, ME, DELTA_E = 1.0, 1.0, 2.0, 30.0 * math.pi / 180.0
I1, LC1, IE, LCE, G = 0.12, 0.5, 0.25, 0.6, 9.81
A1 = I1 + M1 * LC1 * LC1 + IE + ME * LCE * LCE + ME * L1 * L1
A2 = IE + ME * LCE * LCE
A3 = ME * L1 * LCE * math.cos(DELTA_E)
A4 = ME * L1 * LCE * math.sin(DELTA_E)
A5 = (M1 * LC1 + ME * L1) * G
A6 = ME * LCE * G


def model_torque(q, dq, v, a):
    """M(q) a + C(q, dq) v + G(q), eq. (29)."""
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    m11 = A1 + 2.0 * A3 * c2 + 2.0 * A4 * s2
    m12 = A2 + A3 * c2 + A4 * s2
    m22 = A2
    h = A3 * s2 - A4 * c2
    c11, c12, c21 = -h * dq[1], -h * (dq[0] + dq[1]), h * dq[0]
    ce = math.cos(q[0] + q[1] - DELTA_E)
    g1, g2 = A5 * math.cos(q[0]) + A6 * ce, A6 * ce
    return (m11 * a[0] + m12 * a[1] + c11 * v[0] + c12 * v[1] + g1,
            m12 * a[0] + m22 * a[1] + c21 * v[0] + g2)


def short_decimal(x: float) -> float:
    """Rounded to a short decimal so the header is readable; exact in the header."""
    return float(f"{x:.12g}")


def inputs(k: int):
    t = k * DT
    qd = (short_decimal(-1.2 + 0.3 * math.sin(2.0 * t)), short_decimal(0.4 + 0.2 * math.cos(3.0 * t)))
    dqd = (short_decimal(0.6 * math.cos(2.0 * t)), short_decimal(-0.6 * math.sin(3.0 * t)))
    ddqd = (short_decimal(-1.2 * math.sin(2.0 * t)), short_decimal(-1.8 * math.cos(3.0 * t)))
    offset = 0.5 if k >= CLAMP_FROM else 0.0
    q = (short_decimal(qd[0] + 0.01 * math.sin(40.0 * t) + offset),
         short_decimal(qd[1] - 0.008 * math.cos(25.0 * t) - offset))
    dq = (short_decimal(dqd[0] + 0.2 * math.cos(40.0 * t)), short_decimal(dqd[1] + 0.15 * math.sin(25.0 * t)))
    return q, dq, qd, dqd, ddqd


def run():
    int_e = [0.0, 0.0]
    int_s = [0.0, 0.0]
    rows = []
    for k in range(STEPS):
        q, dq, qd, dqd, ddqd = inputs(k)
        tau, s_out = [0.0, 0.0], [0.0, 0.0]
        dq_r, ddq_r = [0.0, 0.0], [0.0, 0.0]
        tau_pi = [0.0, 0.0]
        for i in range(2):
            e = q[i] - qd[i]
            de = dq[i] - dqd[i]
            int_e[i] += e * DT
            lam = LAMBDA[i]
            dq_r[i] = dqd[i] - 2.0 * lam * e - lam * lam * int_e[i]
            ddq_r[i] = ddqd[i] - 2.0 * lam * de - lam * lam * e
            s = dq[i] - dq_r[i]
            int_s[i] += s * DT
            bound = TAU_LIMIT[i] / GAMMA[i]
            int_s[i] = min(max(int_s[i], -bound), bound)
            tau_pi[i] = -K[i] * s - GAMMA[i] * int_s[i]
            s_out[i] = s
        tau_model = model_torque(q, dq, dq_r, ddq_r)
        for i in range(2):
            tau[i] = tau_model[i] + tau_pi[i]
        rows.append((q, dq, qd, dqd, ddqd, s_out, tuple(int_s), tau))
    return rows


def c_pair(v) -> str:
    return "{" + ", ".join(repr(float(x)) for x in v) + "}"


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    rows = run()
    lines = [
        "/* GENERATED at build time by firmware/app/selftest/asmc_reference.py: the ASMC",
        " * (Patel et al. eq. 10-12, Slotine-Li model eq. 29) re-derived in Python from",
        " * the equations. Inputs per step: q, dq (measured), q_d, dq_d, ddq_d; expected:",
        " * S, int(S) after the clamp, tau before saturation. Do not edit. */",
        "#pragma once",
        "",
        f"#define ARMLOOP_ASMC_REF_STEPS {STEPS}",
        f"#define ARMLOOP_ASMC_REF_CLAMP_FROM {CLAMP_FROM}",
        f"#define ARMLOOP_ASMC_REF_DT {DT!r}",
        "",
        "typedef struct {",
        "  double q[2], dq[2], q_d[2], dq_d[2], ddq_d[2];  /* rad, rad/s, rad/s^2 */",
        "  double S[2];      /* rad/s */",
        "  double int_S[2];  /* rad, after the anti-windup clamp */",
        "  double tau[2];    /* N m, before saturation */",
        "} armloop_asmc_ref_step;",
        "",
        "static const armloop_asmc_ref_step armloop_asmc_ref[ARMLOOP_ASMC_REF_STEPS] = {",
    ]
    for q, dq, qd, dqd, ddqd, s, int_s, tau in rows:
        fields = ", ".join(c_pair(v) for v in (q, dq, qd, dqd, ddqd, s, int_s, tau))
        lines.append(f"  {{{fields}}},")
    lines.append("};")
    with open(argv[1], "w", encoding="utf-8") as out:
        out.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
