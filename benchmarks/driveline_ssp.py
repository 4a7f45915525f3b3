"""The driveline SSP of docs/driveline.md: its convergence to the monolithic reference, its energy balance
over a run-up, and its plot (docs/img/driveline_ssp.png).

    python benchmarks/driveline_ssp.py [--fmu dist/HypoidGearPair.fmu] [--out /tmp/driveline] [--png PATH]

Builds the gear FMU (unless --fmu) and the plain-C Shaft.fmu / Inertia.fmu, writes Driveline.ssp (the
example of fmu_src/driveline.py) and runs it in libcosim at communication steps of 400, 200, 100 and 50 us
over 0.1 s against hbm_core.timedomain.driveline's monolithic integration (errors and the observed order
log2 e(dt) / e(dt/2)), then the 0.4 s run-up in libcosim and in fmpy at 100 us with the energy balance, and
draws the run-up.
"""

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

OBSERVE = {"engine": ["w", "work_drive", "kinetic"], "propshaft": ["tau", "spring_energy", "dissipated"],
           "gear": ["x", "pinion_speed_out", "gear_speed_out", "mesh_force_N"],
           "axle": ["tau", "spring_energy", "dissipated"], "vehicle": ["w", "work_load", "kinetic"]}
KEYS = (("engine speed", ("engine", "w"), "omega_e", "rad/s"), ("vehicle speed", ("vehicle", "w"), "omega_v", "rad/s"),
        ("propshaft torque", ("propshaft", "tau"), "T_prop", "N m"), ("axle torque", ("axle", "tau"), "T_axle", "N m"),
        ("pinion speed", ("gear", "pinion_speed_out"), "omega_p", "rad/s"), ("x~", ("gear", "x"), "x", "1"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", help="HypoidGearPair.fmu (default: build it into --out)")
    ap.add_argument("--out", default=os.path.join(ROOT, "dist", "driveline"))
    ap.add_argument("--png", default=os.path.join(ROOT, "docs", "img", "driveline_ssp.png"))
    a = ap.parse_args(argv)
    from fmu_src import driveline as fd
    from hbm_core.timedomain.driveline import integrate_driveline
    os.makedirs(a.out, exist_ok=True)
    gear = a.fmu
    if gear is None:
        from fmu_src.build import build
        gear, _ = build(a.out, quiet=True, discover=False)
    c = {"Shaft.fmu": fd.build_c_fmu(fd.SHAFT, a.out), "Inertia.fmu": fd.build_c_fmu(fd.INERTIA, a.out)}
    dl, speed, torque = fd.example()
    params, fs = fd.gear_pair_model()
    steady = fd.steady_start(dl, speed, torque)
    # the gear pair starts where the master's initialisation leaves it (x~ within 1e-3 of the steady start)
    ssp = fd.write_driveline_ssp(os.path.join(a.out, "Driveline.ssp"), gear, c, dl, speed, torque, 1e-4, 1e-4)
    x0 = fd.run_fmpy(ssp, 1e-4, 1, {"gear": ["x"]}, initial=True)["gear", "x"][0]
    import dataclasses
    start = dataclasses.replace(steady, x=float(x0))
    print(f"start: x~ = {x0!r} (the steady start's {steady.x!r})")

    # 1. convergence over 0.1 s
    t_conv, steps = 0.1, (4e-4, 2e-4, 1e-4, 5e-5)
    ts = steps[-1] * np.arange(int(round(t_conv / steps[-1])) + 1)
    cpu = time.process_time()
    ref = integrate_driveline(params, fs, dl, start, t_conv, ts)
    print(f"monolithic reference, {t_conv} s: {time.process_time() - cpu:.1f} s CPU, {ref.rhs_calls} RHS calls, "
          f"{ref.events} switching events; energy residual {ref.energy['residual'][-1]:.2e} J of "
          f"{ref.energy['W_drive'][-1]:.1f} J")
    prev = None
    print("libcosim, max |co-simulation - reference| over 0.1 s (observed order in brackets):")
    for h in steps:
        ssp = fd.write_driveline_ssp(os.path.join(a.out, "Driveline.ssp"), gear, c, dl, speed, torque, h, t_conv)
        n = int(round(t_conv / h))
        s = fd.run_libcosim(ssp, int(round(h * 1e9)), n, OBSERVE)
        k = int(round(h / steps[-1]))
        e = [np.max(np.abs(s[key] - getattr(ref, attr)[k::k])) for _, key, attr, _ in KEYS]
        print(f"  dt = {h * 1e6:4.0f} us: " + ", ".join(
            f"{name} {v:.2e} {unit}" + (f" ({np.log2(p / v):.2f})" if prev else "")
            for (name, _, _, unit), v, p in zip(KEYS, e, prev or e)))
        prev = e

    # 2. the run-up: libcosim and fmpy at 100 us, energy
    t_end, h = 0.3, 1e-4
    n = int(round(t_end / h))
    ssp = fd.write_driveline_ssp(os.path.join(a.out, "Driveline.ssp"), gear, c, dl, speed, torque, h, t_end)
    cpu = time.process_time()
    lc = fd.run_libcosim(ssp, int(round(h * 1e9)), n, OBSERVE)
    cpu_lc = time.process_time() - cpu
    print(f"run-up: libcosim done ({cpu_lc:.1f} s CPU)", flush=True)
    cpu = time.process_time()
    fm = fd.run_fmpy(ssp, h, n, OBSERVE, initial=True)
    cpu_fm = time.process_time() - cpu
    print(f"run-up: fmpy done ({cpu_fm:.1f} s CPU)", flush=True)
    cpu = time.process_time()
    ref = integrate_driveline(params, fs, dl, start, t_end, fm["t"])
    assert all(np.array_equal(lc[k], fm[k][1:]) for k in lc), "libcosim and the fmpy loop differ"
    cpu_ref = time.process_time() - cpu
    print(f"run-up {t_end} s at {h * 1e6:.0f} us: libcosim {cpu_lc:.1f} s CPU, fmpy {cpu_fm:.1f} s, monolithic "
          f"{cpu_ref:.1f} s; libcosim and fmpy equal bit for bit; max |fmpy - reference|: engine speed "
          f"{np.max(np.abs(fm['engine', 'w'] - ref.omega_e)):.2e} rad/s, propshaft torque "
          f"{np.max(np.abs(fm['propshaft', 'tau'] - ref.T_prop)):.2e} N m")
    E = {k: v[-1] for k, v in ref.energy.items()}
    print(f"energy, monolithic, 0 ... {t_end} s [J]: W_drive {E['W_drive']:.3f} - W_load {E['W_load']:.3f} = "
          f"dKE {ref.energy['KE'][-1] - ref.energy['KE'][0]:.3f} + dV_shafts "
          f"{ref.energy['V_shafts'][-1] - ref.energy['V_shafts'][0]:.4f} + D_shafts {E['D_shafts']:.4f} + E_mesh "
          f"{E['E_mesh']:.4f} (of it D_mesh {E['D_mesh']:.4f}); residual {E['residual']:.2e} J")
    ke = fm["engine", "kinetic"] + fm["vehicle", "kinetic"] + 0.5 * (
        fs.I_p * fm["gear", "pinion_speed_out"] ** 2 + fs.I_g * fm["gear", "gear_speed_out"] ** 2)
    v = fm["propshaft", "spring_energy"] + fm["axle", "spring_energy"]
    d = fm["propshaft", "dissipated"] + fm["axle", "dissipated"]
    bal = fm["engine", "work_drive"] - fm["vehicle", "work_load"] - (ke - ke[0]) - (v - v[0]) - d
    print(f"energy, fmpy at {h * 1e6:.0f} us, from the ports [J]: W_drive {fm['engine', 'work_drive'][-1]:.3f} - "
          f"W_load {fm['vehicle', 'work_load'][-1]:.3f} = dKE {ke[-1] - ke[0]:.3f} + dV_shafts {v[-1] - v[0]:.4f} "
          f"+ D_shafts {d[-1]:.4f} + rest {bal[-1]:.4f} (the reference's E_mesh {E['E_mesh']:.4f}: the coupling "
          f"misses by {bal[-1] - E['E_mesh']:.2e} J)")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = fm["t"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 9.5), sharex=True)
    ax[0].plot(t, fm["engine", "w"], label="engine")
    ax[0].plot(t, fm["gear", "pinion_speed_out"], lw=0.6, label="pinion flange")
    ax[0].plot(t, fs.n * fm["vehicle", "w"], label="vehicle x n")
    ax[0].plot(t, ref.omega_e, "k:", lw=1, label="monolithic (engine)")
    ax[0].set_ylabel("speed [rad/s]")
    ax[0].legend(fontsize=8, ncol=2)
    ax[1].plot(t, fm["propshaft", "tau"], label="propshaft")
    ax[1].plot(t, fm["axle", "tau"] / fs.n, label="axle / n")
    ax[1].plot(t, ref.T_prop, "k:", lw=1, label="monolithic (propshaft)")
    ax[1].set_ylabel("torque [N m]")
    ax[1].legend(fontsize=8)
    ax[2].plot(t, fm["gear", "mesh_force_N"] / 1e3, lw=0.5)
    ax[2].set_ylabel("mesh force [kN]")
    ax[3].plot(t, fm["engine", "work_drive"] - fm["vehicle", "work_load"], label="drive - load work")
    ax[3].plot(t, ke - ke[0], label="kinetic")
    ax[3].plot(t, 100 * (v - v[0] + d), label="100 x (spring + dissipated, shafts)")
    ax[3].plot(t, 1e5 * (bal - ref.energy["E_mesh"]), label="1e5 x coupling energy error")
    ax[3].set_ylabel("energy [J]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(fontsize=8)
    fig.suptitle("Driveline.ssp in fmpy (100 us steps): engine - propshaft - HypoidGearPair.fmu (flanges) - "
                 "axle - vehicle", fontsize=9)
    fig.tight_layout()
    from hbm_core.common.atomic import atomic_open
    with atomic_open(a.png, "wb") as fh:
        fig.savefig(fh, format="png", dpi=90)
    print(f"wrote {a.png}")


if __name__ == "__main__":
    main()
