"""Write the example mesh tables shipped in the package and the drawing of the mesh-data conventions.

    .venv/bin/python docs/generate_mesh_data.py

* hbm_core/model/data/light_load_drive.csv: the ``light-load`` preset's drive flank as LTCA gives it, a
  loaded TE and the mesh stiffness at 20 N m over two mesh cycles of the 9-tooth pinion: k_d = 1e8 N/m
  + 8e6 N/m cos(phi), TE_loaded = e + W / k_d with e = 5 µm sin(phi) (Eq. 30) and W = T_p / lambda_pd1
  (constant radii; hbm_core.model.meshdata: Eq. 31a at rest);
* hbm_core/model/data/light_load_coast.csv: the coast flank's stiffness (the same as the drive's);
* hbm_core/model/data/light_load_{drive,coast}_{10,20,40}Nm.csv: the same pair's mesh at three torques
  (one mesh cycle each, MULTI below): the stiffness grows with the load, its variation and the TE change;
  at 20 N m it is the preset's mesh;
* docs/img/mesh_conventions.png: mesh phase zero, the sign of TE, loaded vs unloaded, the two flanks.
"""

import math
import os

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
Z_P, K1, DK, E1, T_P, LAMBDA_PD1 = 9, 1.0e8, 8.0e6, 5.0e-6, 20.0, 0.030


def tables():
    theta = np.arange(0.0, 2 * 360.0 / Z_P, 0.5)          # deg, two mesh cycles, last row one step short
    phi = Z_P * np.radians(theta)
    k = K1 + DK * np.cos(phi)
    e = E1 * np.sin(phi)
    te = e + (T_P / LAMBDA_PD1) / k
    return theta, phi, k, e, te


def write_tables():
    from hbm_core.common.atomic import write_text   # files are written atomically
    theta, _, k, _, te = tables()
    head = ("# hbm-core mesh table: the light-load preset's drive flank as LTCA gives it (docs/generate_mesh_data.py)\n"
            "# flank = drive\n# te = loaded\n# torque = 20 N m\nroll_angle [deg],te [µm],k [N/m]\n")
    rows = "".join(f"{a:.2f},{t * 1e6:.9f},{kk:.9e}\n" for a, t, kk in zip(theta, te, k))
    out = os.path.join(ROOT, "hbm_core", "model", "data")
    write_text(os.path.join(out, "light_load_drive.csv"), head + rows)
    head = ("# hbm-core mesh table: the light-load preset's coast flank (its stiffness only)\n"
            "# flank = coast\nroll_angle [deg],k [N/m]\n")
    write_text(os.path.join(out, "light_load_coast.csv"),
               head + "".join(f"{a:.2f},{kk:.9e}\n" for a, kk in zip(theta, k)))


#: torque [N m] -> (k_d1 [N/m], k_d cos 1 [N/m], te cos 1, sin 1 [m]) of the example at several torques
MULTI = {10: (0.85e8, 9.0e6, (0.3e-6, 5.2e-6)), 20: (K1, DK, (0.0, E1)), 40: (1.12e8, 6.0e6, (-0.4e-6, 4.6e-6))}


def write_multi_torque_tables():
    from hbm_core.common.atomic import write_text
    theta = np.arange(0.0, 360.0 / Z_P, 0.5)            # deg, one mesh cycle
    phi = Z_P * np.radians(theta)
    out = os.path.join(ROOT, "hbm_core", "model", "data")
    for T, (k1, dk, (ec, es)) in MULTI.items():
        k = k1 + dk * np.cos(phi)
        te = ec * np.cos(phi) + es * np.sin(phi) + (T / LAMBDA_PD1) / k     # loaded: e + W / k_d
        head = (f"# hbm-core mesh table: the light-load pair's drive flank at {T} N m (docs/generate_mesh_data.py)\n"
                f"# flank = drive\n# te = loaded\n# torque = {T} N m\nroll_angle [deg],te [µm],k [N/m]\n")
        write_text(os.path.join(out, f"light_load_drive_{T}Nm.csv"),
                   head + "".join(f"{a:.2f},{t * 1e6:.9f},{kk:.9e}\n" for a, t, kk in zip(theta, te, k)))
        head = (f"# hbm-core mesh table: the light-load pair's coast flank at {T} N m (its stiffness only)\n"
                f"# flank = coast\n# torque = {T} N m\nroll_angle [deg],k [N/m]\n")
        write_text(os.path.join(out, f"light_load_coast_{T}Nm.csv"),
                   head + "".join(f"{a:.2f},{kk:.9e}\n" for a, kk in zip(theta, k)))


def drawing(path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    theta, phi, k, e, te = tables()
    W = T_P / LAMBDA_PD1     # the static mesh force for constant radii (hbm_core.model.meshdata: Eq. 31a at rest)
    fig, ax = plt.subplots(3, 1, figsize=(8.0, 9.5), gridspec_kw=dict(height_ratios=[1, 1.3, 1.1]))
    cyc = 360.0 / Z_P
    a = ax[0]
    a.plot(theta, k / 1e6, "C0", label="k_d(θ), drive flank (Eq. 22)")
    kc = K1 + DK * np.cos(phi + 0.6)     # a coast flank of its own (for the drawing only)
    a.plot(theta, kc / 1e6, "C1--", label="k_c(θ), coast flank: its own table (Eq. 23)")
    for c in (0.0, cyc):
        a.axvline(c, color="k", lw=0.8)
    a.annotate("roll angle θ = 0: mesh phase φ = z_p θ = 0\n(t = 0 of every run; not the table's first row)",
               (0.0, (K1 + DK) / 1e6), (4.0, (K1 + 1.3 * DK) / 1e6), fontsize=8,
               arrowprops=dict(arrowstyle="->", lw=0.8))
    a.set_ylim((K1 - 2.6 * DK) / 1e6, (K1 + 1.9 * DK) / 1e6)
    a.set_ylabel("mesh stiffness [N/µm]")
    a.set_title("Mesh data against pinion roll angle θ (example: z_p = 9, one mesh cycle = 40°)", fontsize=10)
    a.legend(fontsize=8, loc="lower right", ncol=2)
    top = a.secondary_xaxis("top", functions=(lambda t: t / cyc, lambda p: p * cyc))
    top.set_xlabel("mesh phase φ / 2π [mesh cycles]")
    a = ax[1]
    d = W / k
    a.plot(theta, e * 1e6, "C2", label="unloaded (kinematic) TE e(θ), Eq. 30")
    a.plot(theta, te * 1e6 - 0 * d.mean(), "C0", label="loaded TE, drive flank = e + W/k_d (+ const)")
    a.plot(theta, (e - W / kc) * 1e6, "C1--", label="loaded TE, coast flank = e − W/k_c (+ const)")
    i = int(np.argmin(np.abs(theta - 0.25 * cyc)))
    for y1, y2 in ((e[i], te[i]), (e[i], e[i] - W / kc[i])):
        a.annotate("", (theta[i], y2 * 1e6), (theta[i], y1 * 1e6), arrowprops=dict(arrowstyle="->", lw=1.0))
    a.text(theta[i] + 0.6, (e[i] + 0.5 * d[i]) * 1e6, "W/k_d: deflection under\nW = T_p / λ_pd1", fontsize=8)
    a.text(theta[i] + 0.6, (e[i] - 0.6 * d[i]) * 1e6, "−W/k_c: coast load", fontsize=8)
    a.axhline(0.0, color="k", lw=0.5)
    for c in (0.0, cyc):
        a.axvline(c, color="k", lw=0.8)
    a.set_ylabel("TE [µm], > 0: pinion ahead")
    a.set_xlabel("pinion roll angle θ [deg]")
    a.legend(fontsize=8, loc="upper right", ncol=1)
    a = ax[2]
    x = np.linspace(-2.2, 2.2, 400)
    f = np.where(x >= 1, x - 1, np.where(x <= -1, x + 1, 0.0))
    a.plot(x, f, "k")
    a.axvspan(1, 2.2, color="C0", alpha=0.12)
    a.axvspan(-2.2, -1, color="C1", alpha=0.12)
    a.text(1.6, -0.9, "drive flank in contact\nx ≥ b: pinion ahead,\nTE > 0, T_p > 0", ha="center", fontsize=8)
    a.text(-1.6, 0.5, "coast flank in contact\nx ≤ −b: pinion behind\n(T_p < 0 or impact)", ha="center", fontsize=8)
    a.text(0.0, 0.5, "backlash\n−b < x < b", ha="center", fontsize=8)
    a.set_xticks([-2, -1, 0, 1, 2], ["−2b", "−b", "0", "b", "2b"])
    a.set_xlabel("x = δ − e,  δ = λ_p θ_p − λ_g θ_g (Eqs. 16, 18a): the dynamic TE minus the kinematic TE")
    a.set_ylabel("f(x) (Eq. 18e / 31j)")
    a.set_title("Sign of TE: positive with the pinion ahead of the gear", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    write_tables()
    write_multi_torque_tables()
    drawing(os.path.join(ROOT, "docs", "img", "mesh_conventions.png"))
    print("wrote hbm_core/model/data/light_load_{drive,coast}[_{10,20,40}Nm].csv and docs/img/mesh_conventions.png")
