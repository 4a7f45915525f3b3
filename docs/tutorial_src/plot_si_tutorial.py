"""
An axle in SI: mesh data, the frequency response in rpm, a run-up and its Campbell diagram, the FMU
===================================================================================================

The same model as the first tutorial, in an NVH engineer's units: pinion rpm, mesh Hz, DTE in µm, mesh
force in N. It runs at every build of the documentation and in the test suite (``tests/e2e/test_docs.py``);
a cell that fails fails the build. The guide to the SI path, its conventions and file formats:
:doc:`../si`.
"""

# %%
# A gear pair from mesh data
# --------------------------
# The package ships the mesh data of a light-load final drive (9/41 teeth) as LTCA gives it: a *loaded*
# transmission error and the mesh stiffness against pinion roll angle at 20 N m, drive flank, and the coast
# flank's stiffness (:func:`hbm_core.mesh_data_example`). :meth:`hbm_core.GearPair.from_mesh_data` converts
# the loaded TE to the unloaded TE of Eq. (30) (subtracting the deflection W/k sample by sample), fits the
# mesh-harmonic series by least squares and takes the torque from the table; the rest of the pair is given
# in SI. :func:`hbm_core.fit_mesh_data` reports the fit.
import numpy as np
import matplotlib.pyplot as plt

import hbm_core as hc
from hbm_core.frf.nvh import SIColumns

ex = hc.mesh_data_example()
pair = dict(z_p=9, z_g=41, I_p=2e-3, I_g=0.25, lambda_pd1=0.03, lambda_gd1=0.12, b=50e-6, damping_ratio=0.05)
gp = hc.GearPair.from_mesh_data(ex["drive"], ex["coast"], **pair)
print("\n".join(hc.fit_mesh_data(ex["drive"], ex["coast"], **pair).summary()))
conv = gp.dimensionless()            # Eq. (31): the parameters, the scales, the speed axes
print("\n".join(conv.summary()))
print(f"T_p = {gp.T_p} N m, te = {np.round(np.asarray(gp.te) * 1e6, 4)} µm, k_d = {np.round(gp.k_d, 1)} N/m")

# %%
# Its frequency response against pinion rpm
# -----------------------------------------
# The range is given in rpm (``conv.omega_from_rpm``); ``record=SIColumns(conv)`` computes the SI columns of
# every point as part of the run: DTE RMS [µm], mesh force [N], the dynamic factor, the mesh orders 1-5 and
# the half orders 0.5-4.5 [µm]. :func:`hbm_core.plotting.figures.si_frf_figure` draws them against rpm with
# the mesh frequency on top, stable solid, unstable dashed, the folds (where a run-up jumps) and the impact
# onsets marked; ``db=True`` gives the order levels in dB re 1 µm.
from hbm_core.plotting.figures import campbell_figure, runup_figure, si_frf_figure

br = hc.frequency_response(conv.params, conv.omega_from_rpm(3000.0), conv.omega_from_rpm(9000.0),
                           record=SIColumns(conv, n_per_mesh=64))
folds = sorted(conv.rpm_from_omega(e.omega) for e in br.events_of("fold"))
print(br.success, "folds at", [round(f, 1) for f in folds], "rpm")
i = int(np.argmax(br.columns["dte_rms_um"]))
print(f"largest DTE RMS {br.columns['dte_rms_um'][i]:.2f} µm at {br.columns['rpm'][i]:.0f} rpm, "
      f"dynamic factor {br.columns['dynamic_factor'][i]:.2f}")
fig = si_frf_figure(br, panels=("dte", "orders", "dynamic-factor"), db=True,
                    title="light-load pair from its mesh data: frequency response")

# %%
# A run-up, and its Campbell diagram
# ----------------------------------
# :func:`hbm_core.run_up` integrates Eq. (31a) through a speed ramp (the rate converted from rpm/s by
# :func:`hbm_core.timedomain.runup.rate_from_rpm_per_s`) and tracks the mesh orders and half orders in the
# phase domain; ``in_si`` gives rpm and µm. The run-up follows the upper branch beyond the lower fold and
# jumps down just after the upper one. The Campbell diagram draws the orders as lines against rpm over the
# run's waterfall, the mesh mode's natural frequency f_n = omega_n / 2 pi, and the speed where each order
# crosses it: rpm(f_n) / order.
from hbm_core.timedomain.runup import jump_after_fold, rate_from_rpm_per_s

rate = 5000.0   # rpm/s
ru = hc.run_up(conv.params, conv.omega_from_rpm(3000.0), conv.omega_from_rpm(8000.0),
               rate_from_rpm_per_s(rate, conv), block=512).in_si(conv, rate)
jump = jump_after_fold(ru.rpm, ru.orders[:, 0], folds, "up")
print(f"run-up: {len(ru.rpm)} windows; jumps at {jump.speed:.0f} rpm, {jump.delay:+.0f} rpm after the upper fold "
      f"at {jump.fold:.0f} rpm (one window: {jump.resolution:.0f} rpm)")
print(f"f_n = {ru.f_n_hz:.1f} Hz; orders 1, 1.5, 2 cross it at "
      + ", ".join(f"{ru.rpm_at_fn / q:.0f}" for q in (1, 1.5, 2)) + " rpm")
assert jump.fold == folds[-1] and -jump.resolution < jump.delay < 300.0   # it jumps just after the upper fold
fig = runup_figure([ru], br, title=f"run-up at {rate:g} rpm/s over the HBM")
fig = campbell_figure(ru, title="Campbell diagram of the run-up")

# %%
# Meshes at several torques, and an rpm x torque map
# --------------------------------------------------
# Mesh stiffness and TE depend on the load. ``mesh_data_example(torques=True)`` holds the same pair's
# tables at 10, 20 and 40 N m; :meth:`hbm_core.GearPair.from_mesh_data` takes one table per torque, and
# :meth:`hbm_core.GearPair.at_torque` gives the pair at any torque between them, its mesh interpolated
# linearly in each SI coefficient (:doc:`../units`, "Mesh data at several torques").
# :func:`hbm_core.rpm_torque_map` computes the frequency response at each torque (here three, over a narrow
# window to keep the tutorial quick) and its table; the map at a torque is the frequency response of the pair
# at that torque. :func:`hbm_core.plotting.mapfig.map_figure` draws DTE RMS over rpm and torque with the
# folds and contact-loss points on it.
from hbm_core.plotting.mapfig import map_figure

ext = hc.mesh_data_example(torques=True)
gp3 = hc.GearPair.from_mesh_data(ext["drive"], ext["coast"], **pair)
print(f"mesh data at {gp3.mesh.range[0]:g} ... {gp3.mesh.range[1]:g} N m; k_d1 at 10, 15, 40 N m: "
      + ", ".join(f"{gp3.at_torque(T).k_d1 / 1e6:.2f}" for T in (10.0, 15.0, 40.0)) + " N/µm")
m = hc.rpm_torque_map(gp3, (4000.0, 7000.0), (10.0, 40.0), 3)
print(m.message)
rpm_g, T_g, z = m.grid("dte_rms_um")
fig = map_figure(rpm_g, T_g, z, m.landmarks, "DTE RMS [µm]", title="light-load pair: DTE RMS over rpm and torque",
                 z_p=gp3.z_p)

# %%
# The FMU in physical units, through fmpy
# ---------------------------------------
# The Co-Simulation FMU in ``units = physical`` takes the gear pair's SI parameters
# (:func:`fmu_src.si.gear_pair_start_values`), the pinion speed [rad/s] and ``pinion_torque`` [N m] as
# inputs, and gives ``dte_m`` and ``mesh_force_N``. fmpy's ``simulate_fmu`` would take the
# DefaultExperiment's dimensionless step as seconds: give ``output_interval`` (here 1/64 of a mesh
# period). Started on the HBM orbit (``init = hbm``) at 4000 rpm, its DTE RMS over one mesh period equals
# the frequency response's column there.
import shutil
import tempfile

from fmpy import simulate_fmu
from fmu_src.build import build
from fmu_src.si import gear_pair_start_values
from hbm_core.frf.nvh import point_columns

rpm = 4000.0
(s,) = hc.solutions_at(br, conv.omega_from_rpm(rpm))
T = 60.0 / (rpm * gp.z_p)                        # one mesh period [s]
tmp = tempfile.mkdtemp()
fmu, problems = build(tmp, validate=False, quiet=True)
start = gear_pair_start_values(gp) | {"units": 2, "init": 3, "pinion_speed": rpm * 2 * np.pi / 60}
res = simulate_fmu(str(fmu), start_values=start, stop_time=20 * T, output_interval=T / 64,
                   output=["dte_m", "mesh_force_N"])
dte_um = 1e6 * res["dte_m"][-65:-1]             # the last mesh period: 64 samples, its end excluded
hbm_um = point_columns(s, conv.params, conv)["dte_rms_um"]   # the HBM solution at exactly 4000 rpm
print(f"FMU DTE RMS {np.std(dte_um):.5f} µm, HBM {hbm_um:.5f} µm at {rpm:.0f} rpm "
      f"(relative difference {np.std(dte_um) / hbm_um - 1:.1e})")
assert abs(np.std(dte_um) / hbm_um - 1) < 1e-8   # a smooth orbit: the HBM is exact to round-off
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(1e3 * res["time"], 1e6 * res["dte_m"], "b-", lw=0.8, label="FMU (fmpy), init = hbm")
ax.set(xlabel="time [ms]", ylabel="DTE [µm]", title=f"The FMU at {rpm:.0f} rpm, {gp.T_p:g} N m")
ax.legend()
shutil.rmtree(tmp)   # the FMU was built for this run only
