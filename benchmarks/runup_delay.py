"""How far after the HBM fold a run-up or run-down jumps, against the ramp rate (docs/performance.md, "Run-up
jumps"): time integration through the ramp (``run_up``), the
jump where the tracked order-1 DTE amplitude crosses halfway across its largest step
(``runup.jump_after_fold``), the delay from the fold of the HBM branch over the same range.

Pairs: the light-load preset over 4000-7000 rpm (up and down), and Table 1 as an SI pair (the paper's
Section 4.1 scale quantities: b = 20 µm, k_d1 = 1.2e8 N/m, I_p = 0.03 kg m^2, radii 0.026 / 0.1119 m, 10/43
teeth) over omega~ 0.7-1.0 (up: the upper fold of the primary resonance; a run-down from 1.0 has its largest
step elsewhere, not at a fold).

Windows of 2 mesh periods by default (``--window 8``, the CLI's default, blurs the jump over up to one window of
8 periods: 4 x the rpm).

    python benchmarks/runup_delay.py [--rates 125 250 500 1000 2000 4000] [--window 2]
"""

import argparse

import hbm_core as hc
from hbm_core.frf.response import frequency_response
from hbm_core.model import physical as ph
from hbm_core.timedomain.runup import jump_after_fold, rate_from_rpm_per_s, run_up


def table1_si():
    return ph.GearPair.from_dimensionless(hc.baseline(), b=20e-6, k_d1=1.2e8, I_p=0.03, lambda_pd1=0.026,
                                          lambda_gd1=0.1119, z_p=10, z_g=43)


def cases():
    ll = ph.light_load().dimensionless()
    t1 = table1_si().dimensionless()
    return [("light-load", ll, "up", 4000.0, 7000.0), ("light-load", ll, "down", 7000.0, 4000.0),
            ("Table 1 (SI)", t1, "up", t1.rpm_from_omega(0.7), t1.rpm_from_omega(1.0))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[125, 250, 500, 1000, 2000, 4000])
    ap.add_argument("--window", type=int, default=2,
                    help="mesh periods per tracking window (default 2; the CLI's is 8)")
    a = ap.parse_args()
    print("| pair | run | fold [rpm] | " + " | ".join(f"{r:g} rpm/s" for r in a.rates) + " |")
    print("|---|---|---|" + "---|" * len(a.rates))
    for name, c, d, r0, r1 in cases():
        lo, hi = sorted((r0, r1))
        br = frequency_response(c.params, c.omega_from_rpm(lo), c.omega_from_rpm(hi), search="none")
        folds = sorted(c.rpm_from_omega(e.omega) for e in br.events_of("fold"))
        cells, fold = [], None
        for rate in a.rates:
            run = run_up(c.params, c.omega_from_rpm(r0), c.omega_from_rpm(r1), rate_from_rpm_per_s(rate, c),
                         window=a.window).in_si(c, rate)
            j = jump_after_fold(run.rpm, run.orders[:, 0], folds, d)
            if j is None or j.fold is None:
                cells.append(f"no fold before the jump ({j.speed:.0f})" if j else "no jump")
                continue
            fold = j.fold
            cells.append(f"{j.delay:+.1f} ({100 * j.delay / j.fold:+.2f} %; window {j.resolution:.1f})")
        head = f"| {name} | {d} {lo:.0f}-{hi:.0f} rpm | {fold:.1f} | " if fold else f"| {name} | {d} | - | "
        print(head, end="")
        print(" | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
