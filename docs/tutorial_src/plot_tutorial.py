"""
From a gear pair to its FMU: a frequency response, its solutions, time integration, the FMU in fmpy, Dask
=========================================================================================================

This tutorial runs at every build of the documentation and in the test suite (``tests/e2e/test_docs.py``):
a cell that fails fails the build. All quantities are dimensionless (Eq. 31 of Yang & Lim 2011):
displacement in half backlashes b, time in 1/omega_n, frequency in units of the drive-side natural
frequency omega_n.
"""

# %%
# A gear pair
# -----------
# The Table 1 baseline of the paper, with a softer coast side (coast/drive mean mesh stiffness 0.5).
# :class:`hbm_core.Params` is immutable and validated; ``replace`` makes a changed copy.
import numpy as np
import matplotlib.pyplot as plt

import hbm_core as hc

p = hc.baseline().replace(r_k=0.5)
print(p.zeta, p.Tp, p.r_k)

# %%
# Its frequency response, with stability and landmarks
# ----------------------------------------------------
# :func:`hbm_core.frequency_response` traces the period-one branch by harmonic balance and continuation,
# with Floquet multipliers at every point and located landmarks (folds, period doublings, impact onsets).
br = hc.frequency_response(p, 0.2, 2.5)
print(br.success, br.message)
print(len(br.points), "points;", [(e.type, round(e.omega, 4)) for e in br.events][:6])

fig, ax = plt.subplots(figsize=(7, 3.5))
w, rms, st = br.omega, br.rms, br.stable
ax.plot(np.where(st, w, np.nan), np.where(st, rms, np.nan), "b-", label="stable")
ax.plot(np.where(~st, w, np.nan), np.where(~st, rms, np.nan), "r--", label="unstable")
for e in br.events:
    ax.plot(e.omega, e.rms, "k^" if e.type == "fold" else "gs", ms=5)
ax.set(xlabel="omega (mesh frequency / omega_n)", ylabel="RMS of x - mean", title="Frequency response, r_k = 0.5")
ax.legend()

# %%
# The solutions at one frequency
# ------------------------------
# At omega = 0.6 the branch has folded: :func:`hbm_core.solutions_at` returns every period-one solution
# there, each with its Floquet multipliers. :func:`hbm_core.problem_for` gives the HBM problem the branch
# was computed with; its ``orbit`` turns the Fourier coefficients into the time history x(phi).
omega = 0.6
sols = hc.solutions_at(br, omega)
prob = hc.problem_for(br)
phi = np.linspace(0.0, 2.0 * np.pi, 400)
fig, ax = plt.subplots(figsize=(7, 3.5))
for k, s in enumerate(sols):
    print(f"solution {k}: rms = {s.rms:.4f}, stable = {s.stable}, |multipliers| = {np.abs(s.multipliers)}")
    ax.plot(phi / omega, prob.orbit(s.X, phi), "-" if s.stable else "--", label=f"solution {k}")
ax.axhline(1.0, color="grey", lw=0.5)
ax.set(xlabel="t (one mesh period)", ylabel="x", title=f"Period-one solutions at omega = {omega}")
ax.legend()

# %%
# A time integration that lands on one of them
# --------------------------------------------
# Started from rest at the static deflection, the event-located integrator (:func:`hbm_core.integrate`)
# settles on one of the stable solutions; its last period is compared with the HBM orbits.
T = 2.0 * np.pi / omega
t_end = 200 * T
r = hc.integrate(p, 1.0, 0.0, (0.0, t_end), omega=omega, t_eval=np.linspace(t_end - T, t_end, 200))
print(r.success, r.message)
last = r.x
dist = [np.max(np.abs(last - prob.orbit(s.X, omega * r.t))) for s in sols]
k_land = int(np.argmin(dist))
print(f"lands on solution {k_land} (max |x - x_HBM| = {min(dist):.2e}), stable: {sols[k_land].stable}")
assert min(dist) < 1e-3 and sols[k_land].stable   # the build fails if it does not land on a stable HBM orbit
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(r.t, r.x, "k-", lw=2, label="time integration, last period")
ax.plot(r.t, prob.orbit(sols[k_land].X, omega * r.t), "y--", label=f"HBM solution {k_land}")
ax.set(xlabel="t", ylabel="x")
ax.legend()

# %%
# The FMU, built and run through fmpy from the HBM start
# ------------------------------------------------------
# The Co-Simulation FMU (FMI 2.0) of the same model; with ``init = hbm`` it starts on the HBM steady
# state at its frequency (the stable solution of largest RMS), so no transient has to die out.
import tempfile

from fmpy import simulate_fmu
from fmu_src.build import build

tmp = tempfile.mkdtemp()
fmu, problems = build(tmp, validate=False, quiet=True)
# init is an FMI Enumeration, set by its number: 1 rest, 2 state, 3 hbm
res = simulate_fmu(str(fmu), start_values={"init": 3, "omega": omega, "r_k": 0.5}, stop_time=10 * T,
                   output_interval=T / 50, output=["x", "v"])
print(res.dtype.names, len(res))
big = max((s for s in sols if s.stable), key=lambda s: s.rms)
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(res["time"], res["x"], "b-", label="FMU (fmpy), init = hbm")
ax.plot(res["time"], prob.orbit(big.X, omega * res["time"]), "y--", label="HBM, stable solution of largest RMS")
ax.set(xlabel="t", ylabel="x")
ax.legend()
fmu_err = float(np.max(np.abs(res["x"] - prob.orbit(big.X, omega * res["time"]))))
print("max |x_FMU - x_HBM| =", fmu_err)
assert fmu_err < 1e-3   # started on the HBM orbit, the FMU stays on it
import shutil

shutil.rmtree(tmp)   # the FMU was built for this run only

# %%
# A small parametric study on Dask
# --------------------------------
# Independent frequency responses for three damping ratios, on a local Dask cluster (one process,
# threads; any ``concurrent.futures`` executor works the same way).
from dask.distributed import Client, LocalCluster

with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster, \
        Client(cluster) as client:
    zetas = [0.03, 0.05, 0.08]
    futures = [client.submit(hc.frequency_response, p.replace(zeta=z), 0.2, 2.5, stability=False, pure=False)
               for z in zetas]
    branches = client.gather(futures)
fig, ax = plt.subplots(figsize=(7, 3.5))
for z, b in zip(zetas, branches):
    print(f"zeta = {z}: peak RMS {b.rms.max():.3f} at omega = {b.omega[np.argmax(b.rms)]:.3f}")
    ax.plot(b.omega, b.rms, label=f"zeta = {z}")
ax.set(xlabel="omega", ylabel="RMS of x - mean", title="Damping study on Dask")
ax.legend()
