"""documentation/index.html of the HypoidGearPair FMU, generated from its final model description.

The variable table (name, causality, type, unit, start, meaning) is read from modelDescription.xml,
so it cannot drift from the FMU; the prose explains what a tool user needs besides: the unit modes,
the start modes, how the HBM start picks a solution, the driveline ports and their equations.
"""

from __future__ import annotations

import html
from xml.etree import ElementTree as ET

_CSS = """body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}
table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #bbb;padding:2px 6px;vertical-align:top}
th{background:#eee}code{background:#f4f4f4}"""

_PROSE = """
<h2>Model</h2>
<p>The 1-DOF dimensionless model of a hypoid or spiral bevel gear pair, Eq. (31a) of Yang &amp; Lim,
<i>An enhanced multi-term harmonic balance solution for nonlinear period-one dynamic motions in right-angle gear
pairs</i>, Nonlinear Dynamics (2011): backlash 2b; time-varying, asymmetric (drive/coast) mesh stiffness, damping
and directional rotation radii; excitation by the kinematic transmission error. The state is the dynamic
displacement x~ = (delta - e)/b, its velocity and the mesh phase; it is integrated with event location at the
contact surfaces (DOP853). Inputs are held over a communication step; the mesh phase is integrated, so run-ups
are exact in phase. Any step size, variable steps, and getting, setting and serializing the FMU state are
supported.</p>

<h2>Units: <code>units</code></h2>
<ul>
<li><b>dimensionless</b> (the default): time is t~ = omega_n t; inputs <code>omega</code> (mesh frequency /
omega_n) and <code>Tp</code> (T~p, Eq. 31d). The DefaultExperiment (stopTime 300, stepSize 0.05) is in these
units: about 24 mesh periods at omega = 0.5.</li>
<li><b>physical</b>: time in s; the mesh frequency comes from <code>pinion_speed</code> [rad/s] times the tooth
count <code>z_p</code> (<code>frequency_input = pinion_speed</code>, the default) or from
<code>mesh_frequency</code> [rad/s]; the torque input is <code>pinion_torque</code> [N.m]. For the
DefaultExperiment's span use stopTime = 300 / omega_n s and stepSize = 0.05 / omega_n s (omega_n is the calculated
parameter <code>omega_n</code>: 2175 rad/s at the start values, so 0.138 s and 23 us). A communication step
longer than one mesh period (2 pi / mesh frequency) samples the outputs below the mesh frequency (aliased): the
first one logs a notice (status OK, category <code>logEvents</code>) naming the mesh period and the step. fmpy's
<code>simulate_fmu</code> takes the DefaultExperiment's 0.05 as 0.05 s: give it <code>output_interval</code>.</li>
</ul>
<p>The outputs come in both unit systems whatever <code>units</code> is: <code>x, v, dte, mesh_force</code>
dimensionless, <code>x_m</code> [m], <code>v_m_s</code> [m/s], <code>dte_m</code> [m], <code>mesh_force_N</code>
[N], <code>pinion_mesh_torque</code> and <code>gear_mesh_torque</code> [N.m] in SI. The scales are those of
Eqs. (18)-(31): length b, time 1/omega_n with omega_n = sqrt(k_d1/m_ed1), force k_d1 b, torque b omega_n^2 I_p /
lambda_pd1.</p>
<h3>Parameters in each mode</h3>
<ul>
<li><b>physical</b>: the model is the SI description of the gear pair (hbm_core's <code>GearPair</code>; its
fields, units, ranges and rules: the table "SI fields of the gear pair" below). The series are SI parameters
by mesh harmonic, <code>k_d_cos1, k_d_sin1, ..., k_d_sin3</code> (likewise <code>k_c_*</code>,
<code>lambda_pd_*, lambda_pc_*, lambda_gd_*, lambda_gc_*</code>) and the transmission error <code>te_cos1 ...
te_sin3</code>. A coast-side mean not set (k_c1, lambda_pc1, lambda_gc1, c_c1) follows the drive side; the
coast-side series keep their own values. Damping is <code>damping_ratio</code> or <code>c_d1</code> (and
<code>c_c1</code>), not both: the same rules, and the same messages, as GearPair (a set damping_ratio or c_d1
replaces the other one's start value; c_c1 beside a damping ratio is an error). The SI start values hold Table 1's
excitation for the Table 2 pair: excitation terms left at their start values beside SI parameters of your own are
listed at initialisation (category <code>logInit</code>). A <code>config_file</code> must then hold one
<code>[gear_pair]</code> table (the same fields, any series length); the SI parameters set by the importer go on
top of it. Implausible values (outside the usual ranges of the table, a TE larger than the backlash, ...) are
logged as Warnings.</li>
<li><b>dimensionless</b>: the model is the parameter set of Eq. (31): <code>zeta, sigma, r_k, r_da, r_p, r_g</code>
and the series <code>k_d2 ... k_d7</code>, ..., <code>e2 ... e7</code> (paper index 2 ... 7), or a
<code>config_file</code> of them, or a <code>[gear_pair]</code> table alone (the SI description: the whole
parameter set and its scales; a <code>[physical]</code> table is refused, naming <code>[gear_pair]</code>); the scales come from <code>b, k_d1, I_p, lambda_pd1, lambda_gd1</code> and
sigma, m_ed1 = I_p / (lambda_pd1^2 (1 + sigma)) (Eqs. 18c, 31c).</li>
</ul>
<p>Every parameter reads back the value in use after initialisation, in both modes: in units = physical
<code>sigma, zeta</code> and the series of Eq. (31) give the conversion of the gear pair; in units = dimensionless
<code>I_g, damping_ratio, te_sin1, ...</code> give the SI values the dimensionless set means. A parameter set to a
value other than its start value (and than the value in use) that the chosen mode does not use is an
<b>fmi2Error</b> at fmi2ExitInitializationMode, naming it and what to set instead (sigma in units = physical: set
I_g). <code>x_switch, x_switch_g</code> (model choices in x~), the start settings and the tolerances are the
same in both modes. The start values of the SI parameters are the dimensionless defaults (Table 1) for the
quantities the paper's Table 2 quotes (b = 20 µm, k_d1 = 1.2e8 N/m, I_p = 0.03 kg m^2, lambda_pd1 = 0.026 m,
lambda_gd1 = 0.1119 m, 10/43 teeth; so I_g = 0.741 kg m^2, damping ratio 0.0525, TE -10 µm sin 1); the physical
inputs start at the dimensionless defaults omega = 0.5, Tp = 0.1, so the FMU runs as it stands in either mode, the
same model. An input that the chosen mode does not read and that was set to a value other than its start value
is a <b>Warning</b> at initialisation (a master may connect every port whatever the mode).</p>
<p>Status: a notice (a start value in use, a term that is zero because it was not given, the torque of a
config_file, a long step) is logged with status OK in a category (<code>logInit</code>, <code>logEvents</code>,
<code>logHBM</code>), so a strict master runs on. fmi2Warning is only for what went wrong: an input or
<code>hbm_index</code> set that the choices do not read, a gear pair outside the usual ranges (the table below),
and, at fmi2Instantiate, a rejected <code>HBM_CORE_PYTHON</code>, an unusable cache folder, a damaged cached copy,
numba missing, or kernels compiled on this machine.</p>

<h2>Driveline ports (units = physical)</h2>
<p>Connect a shaft speed to <code>pinion_speed</code> [rad/s] (mesh frequency = z_p Omega_p) and a torque to
<code>pinion_torque</code> [N.m]. With a <code>config_file</code>, its <code>[gear_pair]</code> <code>T_p</code> is
the start value of <code>pinion_torque</code> when the importer did not set that input: the run is that of
<code>pinion_torque = T_p</code>, and <code>pinion_torque</code> reads back T_p after the start (a notice, category
<code>logInit</code>). A <code>pinion_torque</code> the importer set wins: the master gives the torque (the unused
T_p is a notice, not a Warning). The mesh acts on the shafts with the dynamic mesh force W
(<code>mesh_force_N</code>, restoring + damping) along the directional rotation radii (Eqs. 1a-b):</p>
<pre>
I_p theta_p'' = T_p - pinion_mesh_torque,   pinion_mesh_torque = lambda_p(x) W = lambda_pd1 lambda~_p(x~) W
I_g theta_g'' = gear_mesh_torque - T_g,     gear_mesh_torque   = lambda_g(x) W = lambda_gd1 lambda~_g(x~) W
lambda~_p(x~) = lambda~_pd (x~ >= x_switch), r_p lambda~_pc (below)          (Eq. 31l)
lambda~_g(x~) = lambda~_gd (x~ >= x_switch), r_g lambda~_gc (below)          (Eq. 31m)
</pre>
<p>In static balance pinion_mesh_torque = T_p and gear_mesh_torque = T_p lambda_gd1 / lambda_pd1 = T_g (Eq. 31e).
No output depends directly on an input within a step (ModelStructure/Outputs declare empty dependencies): every
output is a function of the state, so a loop through a shaft model (speed in, torque back) is no algebraic loop.
The gear ratio <code>z_g / z_p</code> is the calculated parameter <code>gear_ratio</code>.</p>

<h2>Driveline causality: <code>coupling</code></h2>
<p>A structural parameter (fixed; set before fmi2ExitInitializationMode). The ports of each mode, all SI
(units = physical; <code>coupling = flanges</code> in units = dimensionless is an fmi2Error at
fmi2ExitInitializationMode). The causality and unit of each port are the variable's (the table "Variables" below):</p>
{ports}
<p><b>Inertias.</b> In <b>speed</b> mode the FMU holds no rigid-body inertia: I_p and I_g only set the mesh's
effective mass m_ed1 (Eq. 18c) of the relative motion; the neighbouring models carry the pinion and gear bodies'
inertias with their shafts. In <b>flanges</b> mode I_p and I_g are inside: the pinion with its rigidly attached
shaft up to the pinion flange, the gear (ring gear, and what turns rigidly with it) up to the gear flange. The
neighbours hold everything beyond the flanges (propshaft, engine, differential and axle shafts, wheels) and must
not count I_p or I_g again. The FMU integrates Eqs. (1a-b) as the rigid-body motion J theta_r'' = T_p - T_g / n
(J = I_p + I_g / n^2, n = lambda_gd1 / lambda_pd1) together with the relative motion of Eq. (31a) in the
coordinate delta = lambda_pd1 theta_p - lambda_gd1 theta_g (Eq. 16), with both torques (Eq. 18a); the mesh phase
is z_p times the integrated rigid-body pinion angle. The flange angles and speeds are the rigid body plus each
shaft's share of the mesh deflection: theta_p = theta_r + delta / (lambda_pd1 (1 + sigma)), theta_g = theta_r / n
- sigma delta / (n lambda_pd1 (1 + sigma)). With balanced torques (T_g = n T_p) the speed stays constant and the
relative motion is the HBM orbit of Eq. (31a).</p>
<p><b>Flange compliance</b> belongs to the neighbouring shaft models: the model's shafts and bearings are rigid
(the paper's Sect. 2) and its flanges are the rigid gear bodies' own. A shaft's torsional spring-damper has its
own state (its twist), needs an inertia at both ends and gives a torque from the angle and speed difference across
it: so it takes our angle and speed and returns the torque, which is the causality of the flange ports, and
since no output of this FMU depends directly on an input there is no algebraic loop.</p>
<p><b>Communication step.</b> The mesh itself is integrated inside the FMU with event location at any step;
the step only samples what the flanges exchange. The flange speeds carry the mesh vibration at the mesh
frequency z_p Omega_p and near the mesh's natural frequency omega_n (<code>omega_n</code>: 2175 rad/s, 346 Hz
at the start values, a period of 2.9 ms); held torques over a step are a zero-order hold of a coupling whose
stiffness is the neighbour's shaft. Use steps of at most 1/20 of the shortest of the mesh period
2 pi / (z_p Omega_p), the mesh period 2 pi / omega_n (0.14 ms at the start values) and the period of the
neighbouring shaft mode sqrt(k_shaft / J_neighbour); for the rigid-body motion alone (no mesh vibration wanted in
the neighbours) the shaft mode's 1/20 suffices.</p>

<h2>Start modes: <code>init</code></h2>
<ul>
<li><b>rest</b>: the static balance under the starting torque at the start phase phi0 (x~'' = 0 with the mesh coefficients of that phase, Eq. 31a), v = 0: a gear pair started at rest with the shaft standing still stays there.</li>
<li><b>state</b>: x~ = x0, x~' = v0 (dimensionless), phase phi0.</li>
<li><b>hbm</b>: on a period-one steady state at the starting frequency, with no transient. The FMU traces the
HBM frequency response (R = <code>hbm_harmonics</code> harmonics, pseudo-arclength continuation over
[hbm_omega_min, hbm_omega_max], widened to contain the starting frequency), takes every period-one solution at
that frequency with its Floquet stability, picks one by <code>hbm_branch</code>, polishes it by shooting onto the
exact periodic orbit and starts at mesh phase phi0. The solutions and the one picked are logged (category
<code>logHBM</code>); <code>init_solutions, init_rms, init_mean, init_stable</code> report them.</li>
</ul>
<p>The initial unknowns (the outputs and calculated parameters) are computed from the parameters and inputs when
they are read in Initialization Mode, and again if any of them changes before fmi2ExitInitializationMode, so a
master can pass the start values on to connected FMUs. A start that cannot be made (no solution by the rule, bad
parameters) is fmi2Error at that call, with the reason in the log.</p>

<h2>How the HBM start picks a solution: <code>hbm_branch</code></h2>
<ul>
<li><b>stable-max</b> (default): the stable solution with the largest RMS of x - mean (at a jump frequency,
the upper, impacting branch);</li>
<li><b>stable-min</b>: the stable solution with the smallest RMS;</li>
<li><b>max</b>, <b>min</b>: the largest or smallest RMS, stable or not (an unstable start departs);</li>
<li><b>index</b>: solution <code>hbm_index</code> in branch order (0 is the first met coming from low frequency);
an index beyond <code>init_solutions</code> - 1 is an error naming the valid range.</li>
</ul>
<p>A rule asking for a stable solution where none exists (e.g. between the period doublings of the primary
branch, omega~ = 0.84 ... 1.80 for the baseline) does what <code>hbm_fallback</code> says:</p>
<ul>
<li><b>error</b> (default): fmi2Error at fmi2ExitInitializationMode, listing the solutions and their largest
Floquet multiplier;</li>
<li><b>rest</b>: the start of <code>init = rest</code> at the starting frequency;</li>
<li><b>nearest</b>: the stable period-one orbit of the branch (and its detached branches) nearest in frequency,
omega', polished by shooting at omega' and entered at mesh phase phi0, run at the starting frequency: it is not
periodic there, so a transient follows (towards whatever the motion does there, e.g. period two).
<code>init_rms, init_mean, init_stable</code> are that orbit's (at omega'), <code>init_solutions</code> the
number of solutions at the starting frequency.</li>
</ul>
<p>One notice (status OK, category <code>logHBM</code>) says which fallback was taken and why
("init = hbm: no stable period-one orbit at omega = ...; hbm_fallback = nearest: ..."). A branch that could not
be traced completely is an error whatever <code>hbm_fallback</code> is (the list of solutions could be
incomplete); so are the rules <b>max</b>, <b>min</b> and <b>index</b>, which ask for no stability.</p>

<h2>Choosing everything with Reals and Integers</h2>
<p><code>units, frequency_input, init, hbm_branch, hbm_fallback, coupling</code> are Enumerations (set with fmi2SetInteger: the values
below), <code>z_p, z_g, hbm_index, hbm_harmonics</code> Integers; <code>config_file</code> is the only String and
is optional: every parameter has a scalar variable (series to the 3rd harmonic; longer series need the file).</p>
<p>For masters that cannot set Enumerations each has an Integer twin, <code>units_int, frequency_input_int,
init_int, hbm_branch_int, hbm_fallback_int, coupling_int</code>: a parameter of its own (its own value reference; the FMU has no aliases, so a
master that writes every start value cannot undo a choice), start 0, range 0 to the number of items. 0 follows the
Enumeration; 1 ... n choose that item and win over the Enumeration at its start value. An Enumeration set to one
item and its twin to another is an error at fmi2ExitInitializationMode naming both (set one of them; the twin = 0
follows the Enumeration). Each reads back its own value; the choices in effect, and which variable made each, are
logged at initialisation (category <code>logInit</code>).</p>
"""


def _start(sv, enums):
    for child in sv:
        start = child.get("start")
        if start is None:
            return {"calculated": "(calculated)"}.get(sv.get("initial"), "")
        if child.tag == "Enumeration":
            items = enums.get(child.get("declaredType"), [])
            k = int(start)
            return f"{start} ({items[k - 1][0]})" if 1 <= k <= len(items) else start
        return start
    return ""


def _ports(root, e):
    """The table of each coupling mode's ports (fmu_src/variables.py: COUPLING_PORTS, MESH_PORTS) with the
    causality and unit of each variable as modelDescription.xml declares them, and the physical inputs a mode
    does not read."""
    from .variables import COUPLING_PORTS, MESH_PORTS
    decl = {sv.get("name"): (sv.get("causality", "local"), sv[0].get("unit", "")) for sv in root.find("ModelVariables")}
    # the inputs of units = physical (the dimensionless ones, omega and Tp, are unit "1")
    physical_inputs = [n for n, (c, u) in decl.items() if c == "input" and u not in ("", "1")]
    rows = []
    for mode, ports in [*COUPLING_PORTS.items(), ("both", MESH_PORTS)]:
        unused = [n for n in physical_inputs if n not in ports] if mode != "both" else []
        label = f"{mode} (default)" if mode == "speed" else mode
        for i, (name, role) in enumerate(ports.items()):
            causality, unit = decl[name]
            head = f'<td rowspan="{len(ports) + bool(unused)}">{e(label)}</td>' if i == 0 else ""
            rows.append(f'<tr class="port">{head}<td>{e(causality)}</td><td><code>{e(name)}</code></td>'
                        f"<td>{e(unit)}</td><td>{e(role)}</td></tr>")
        if unused:
            rows.append(f'<tr class="unused"><td>not read</td><td>{", ".join(f"<code>{e(n)}</code>" for n in unused)}'
                        "</td><td></td><td>inputs of the other mode: set away from their start values, a Warning"
                        "</td></tr>")
    return ('<table class="ports"><tr><th>mode</th><th>causality</th><th>variable</th><th>unit</th><th>role</th>'
            "</tr>\n" + "\n".join(rows) + "\n</table>")


def _si_fields(e):
    """The table of the gear pair's SI fields (hbm_core.model.gear_fields.GEAR_PAIR_FIELDS)."""
    from hbm_core.model.gear_fields import GEAR_PAIR_FIELDS
    rows = []
    for f in GEAR_PAIR_FIELDS.values():
        usual = f"{f.usual[0]:g} ... {f.usual[1]:g}" if f.usual else ""
        rows.append(f"<tr><td><code>{e(f.name)}</code></td><td>{e(f.fmi_unit)}</td><td>{e(f.range_text())}</td>"
                    f"<td>{e(usual)}</td><td>{e(f.description)}</td><td>{e(f.dimensionless)}</td></tr>")
    return ("<h2>SI fields of the gear pair</h2>\n<table><tr><th>field</th><th>unit</th><th>range</th><th>usual"
            "</th><th>meaning</th><th>in Eq. (31)</th></tr>\n" + "\n".join(rows) + "\n</table>")


def render(xml_bytes: bytes, interface: dict) -> str:
    root = ET.fromstring(xml_bytes)
    enums = interface.get("enumerations", {})
    e = html.escape
    rows = []
    for sv in root.find("ModelVariables"):
        child = sv[0]
        typ = child.tag + (f" {child.get('declaredType')}" if child.get("declaredType") else "")
        rows.append(f"<tr><td><code>{e(sv.get('name'))}</code></td><td>{e(sv.get('causality', 'local'))}</td>"
                    f"<td>{e(sv.get('variability', 'continuous'))}</td><td>{e(typ)}</td>"
                    f"<td>{e(child.get('unit', ''))}</td><td>{e(_start(sv, enums))}</td>"
                    f"<td>{e(sv.get('description', ''))}</td></tr>")
    types = []
    for name, items in enums.items():
        lines = "<br>".join(f"{v} <code>{e(it)}</code>: {e(desc)}" for v, (it, desc) in enumerate(items, start=1))
        types.append(f"<tr><td><code>{e(name)}</code></td><td>{lines}</td></tr>")
    de = root.find("DefaultExperiment")
    de_text = ", ".join(f"{k} {v}" for k, v in de.attrib.items()) if de is not None else "none"
    title = e(root.get("modelName", ""))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title><style>{_CSS}</style></head><body>
<h1>{title} (FMI 2.0 Co-Simulation)</h1>
<p>{e(root.get('description', ''))}</p>
<p>Version {e(root.get('version', ''))}, GUID <code>{e(root.get('guid', ''))}</code> (computed from the model
description's content), generated by {e(root.get('generationTool', ''))}. DefaultExperiment: {e(de_text)}.</p>
{_PROSE.replace("{ports}", _ports(root, e))}
{_si_fields(e)}
<h2>Enumeration types</h2>
<table><tr><th>type</th><th>items (value, name: meaning)</th></tr>
{chr(10).join(types)}
</table>
<h2>Variables</h2>
<table><tr><th>name</th><th>causality</th><th>variability</th><th>type</th><th>unit</th><th>start</th>
<th>meaning</th></tr>
{chr(10).join(rows)}
</table>
</body></html>
"""
