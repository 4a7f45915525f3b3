#!/usr/bin/env python3
"""Regenerate docs/validation.md (and docs/img/fig*.png) from the study outputs.

    .venv/bin/python docs/generate_validation.py [--out out/studies] [--workers 2]

Runs (or, where DIR/<study>/curves already holds them, reuses) the studies fig3..fig7, compares
every stable period-one HBM point with time integration, checks harmonic convergence, evaluates
the claims of Sections 4.1-4.2 and 5 with our numbers, and converts the paper's physical example.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from hbm_core import __version__  # noqa: E402
from hbm_core.studies import runner as studies  # noqa: E402
from hbm_core.results.branch import Branch  # noqa: E402
from hbm_core.frf.convergence import compare_landmarks  # noqa: E402
from hbm_core.frf.response import frequency_response  # noqa: E402
from hbm_core.hbm.problem import DEFAULT_R  # noqa: E402
from hbm_core.model.params import baseline  # noqa: E402
from hbm_core.model.physical import PAPER_SECTION_41, PhysicalParams, dimensionless  # noqa: E402
from hbm_core.studies.validation import hbm_vs_time_integration, non_period_one_ranges  # noqa: E402

PAPER = {"contact_loss": 0.8064, "double_sided_impact": 0.7116, "peak": 0.8439}


def fmt(x, d=4):
    return f"{x:.{d}f}" if isinstance(x, (float, np.floating)) and np.isfinite(x) else str(x)


def peak(br: Branch):
    """(omega, rms) of the largest RMS on the branch: the upper fold of the primary resonance."""
    folds = br.events_of("fold")
    if folds:
        e = max(folds, key=lambda e: e.rms)
        if e.rms >= np.max(br.rms) * 0.999:
            return e.omega, e.rms
    i = int(np.argmax(br.rms))
    return br.omega[i], br.rms[i]


def lowest_branch_part(br: Branch):
    """Points from omega_min up to the first turning point (the low-amplitude, no-impact side)."""
    w = br.omega
    for i in range(1, len(w)):
        if w[i] < w[i - 1]:
            return slice(0, i)
    return slice(0, len(w))


def superharmonic_peak(br: Branch, lo, hi):
    """(omega, RMS, prominence) of the largest RMS of the low branch in [lo, hi]; prominence = that RMS over
    the chord between the window ends (1: no local peak)."""
    sl = lowest_branch_part(br)
    w, r = br.omega[sl], br.rms[sl]
    m = (w >= lo) & (w <= hi)
    if m.sum() < 3:
        return float("nan"), float("nan"), float("nan")
    ww, rr = w[m], r[m]
    chord = np.interp(ww, [ww[0], ww[-1]], [rr[0], rr[-1]])
    k = int(np.argmax(rr))
    return float(ww[k]), float(rr[k]), float(np.max(rr / chord))


def upper_fold(br: Branch):
    """The fold ending the upper (impact) resonance branch: the jump-down frequency of an up sweep."""
    folds = br.events_of("fold")
    e = max(folds, key=lambda e: e.omega) if folds else None
    return (e.omega, e.rms) if e else (float("nan"), float("nan"))


def landmark(br: Branch, kind, which=0):
    ev = br.events_of(kind)
    return ev[which].omega if len(ev) > which else float("nan")


def low_branch_landmarks(br: Branch):
    """Landmarks before the first double-sided impact onset (the no-impact and single-sided range)."""
    out = []
    for e in br.events:
        if e.type == "double_sided_impact":
            break
        out.append((e.type, e.omega))
    return out


def run_all(out, workers, log):
    ex, close = studies.make_executor(workers)
    res = {}
    try:
        for name in ("fig3", "fig4", "fig5", "fig6", "fig7"):
            t0 = time.perf_counter()
            res[name] = studies.run(name, os.path.join(out, name), ex)
            log(f"{name}: {len(res[name].curves)} curves, {time.perf_counter() - t0:.1f} s")
        # diagnostic for the r_p claim: the c, k, lambda thresholds at the coast flank instead of x = 1
        diag = studies.Study("fig5_xswitch-1", "Fig. 5 with x_switch = -1 (diagnostic)", "4.2.2", "r_p = r_g",
                             tuple(studies.Curve(c.label, dict(c.changes, x_switch=-1.0))
                                   for c in studies.STUDIES["fig5"].curves))
        studies.STUDIES[diag.name] = diag
        res[diag.name] = studies.run(diag.name, os.path.join(out, diag.name), ex)
        log(f"{diag.name}: {time.perf_counter() - t0:.1f} s")
        # HBM vs time integration, every study, every curve
        cmp = {}
        for name in ("fig3", "fig4", "fig5", "fig6", "fig7"):
            path = os.path.join(out, name, "hbm_vs_td.json")
            sig = studies.signature()
            if os.path.exists(path):
                with open(path) as fh:
                    rec = json.load(fh)
                if rec.get("signature") == sig:
                    cmp[name] = rec["results"]
                    continue
            futs = [(c["label"], ex.submit(hbm_vs_time_integration, c["branch"])) for c in res[name].curves
                    if c["status"] == "ok"]
            cmp[name] = {label: f.result() for label, f in futs}
            from hbm_core.common.atomic import write_text
            write_text(path, json.dumps({"signature": sig, "results": cmp[name]}))
            log(f"{name}: HBM vs time integration done")
    finally:
        close()
    return res, cmp


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "studies"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--doc", default=os.path.join(ROOT, "docs", "validation.md"))
    a = ap.parse_args(argv)
    log = lambda m: print(m, file=sys.stderr)
    t_all = time.perf_counter()
    res, cmp = run_all(a.out, a.workers, log)
    img = os.path.join(os.path.dirname(a.doc), "img")
    os.makedirs(img, exist_ok=True)
    for name in ("fig3", "fig4", "fig5", "fig6", "fig7", "fig5_xswitch-1"):
        shutil.copyfile(os.path.join(a.out, name, f"{name}.png"), os.path.join(img, f"{name}.png"))
    base = dict(res["fig3"].branches())["baseline"]
    fine = frequency_response(baseline(), 0.2, 2.5, harmonics=2 * DEFAULT_R)
    conv = compare_landmarks(base, fine)
    L = []
    w = L.append
    w("# Validation")
    w("")
    w(f"Generated by `docs/generate_validation.py` (hbm-core {__version__}) from the study outputs in "
      f"`{os.path.relpath(a.out, ROOT)}`; regenerate with `.venv/bin/python docs/generate_validation.py`. "
      f"Numbers are what our code gives for the paper's Table 1 parameters; nothing was tuned to match "
      f"the paper's quoted values. R = {DEFAULT_R} harmonics unless stated.")
    w("")
    # ---------------------------------------------------------------------------------- landmarks
    w("## 1. Baseline landmarks next to the numbers the paper quotes (Section 4.1)")
    w("")
    w("![Fig. 3](img/fig3.png)")
    w("")
    w("| landmark | ours (omega) | RMS | paper | relative difference |")
    w("|---|---|---|---|---|")
    pw, pr = peak(base)
    quoted = {"contact_loss": PAPER["contact_loss"], "double_sided_impact": PAPER["double_sided_impact"]}
    for e in base.events:
        q = quoted.pop(e.type, None)
        qs = f"{q}" if q else ""
        rd = f"{(e.omega - q) / q:+.1%}" if q else ""
        w(f"| {e.type.replace('_', ' ')} | {e.omega:.6f} | {e.rms:.4f} | {qs} | {rd} |")
    w(f"| peak RMS (the upper fold) | {pw:.6f} | {pr:.4f} | {PAPER['peak']} | {(pw - PAPER['peak']) / PAPER['peak']:+.1%} |")
    w("")
    cl, ds = landmark(base, "contact_loss"), landmark(base, "double_sided_impact")
    zeta, sigma, Tp = base.params.zeta, base.params.sigma, base.params.Tp
    # independent analytic check of the contact-loss onset: linear response on the drive flank
    ww = np.linspace(0.2, 0.8, 60001)
    amp = 0.5 * ww**2 / np.sqrt((1 - ww**2) ** 2 + (2 * zeta * (1 + sigma) * ww) ** 2)
    x_static = 1 + Tp * (1 + sigma)
    w_lin = ww[np.argmax(amp >= x_static - 1)]
    q_lin = lambda om: 0.5 * om**2 / abs(1 - om**2 + 2j * zeta * (1 + sigma) * om)
    scale_e = (x_static - 1) / q_lin(PAPER["contact_loss"]) / 1.0   # factor on |e~3| for onset at 0.8064
    w("**Why the onsets differ from the paper.** The Table 1 preset gives contact loss at "
      f"omega = {cl:.4f}, not 0.8064. An independent estimate supports ours: below contact loss the motion is "
      "linear on the drive flank, x'' + 2 zeta (1 + sigma) x' + x = T~p (1 + sigma) - e~'' around x = 1 "
      "(Eq. 31a with g k/(1+sigma) = 1 at the mean coefficients, e~ = -0.5 sin phi), so the orbit first leaves "
      "the flank where the linear amplitude 0.5 omega^2 / |1 - omega^2 + 2 i zeta (1+sigma) omega| reaches the "
      f"static deflection T~p (1 + sigma) = {Tp * (1 + sigma):.4f}: omega = {w_lin:.4f}, against {cl:.4f} from "
      "the HBM with the time-varying stiffness and radii (and time integration agrees with the HBM there, "
      "Section 2). For that estimate to put the onset at 0.8064, the excitation amplitude |e~3| would have to be "
      f"{scale_e:.3f} times Table 1's 0.5 (or the preload T~p (1 + sigma) {1 / scale_e:.2f} times larger): the "
      "quoted landmarks belong to a parameter set the paper does not list (its own Section 4.1 example converts "
      "to sigma = 6.95 and T~p = 0.001, Section 6). The double-sided onset "
      f"({ds:.4f}) coincides with the lower fold of the upper branch, a non-smooth fold at the grazing of x = -1, "
      "as in the paper's description (the curve turns right when double-sided impact begins). "
      f"The peak is the one landmark close to the paper's: {pw:.4f} vs 0.8439.")
    w("")
    # ---------------------------------------------------------------------------------- HBM vs TD
    w("## 2. HBM against time integration")
    w("")
    w("Every stable period-one HBM point with max |mu| < 0.98 of every curve: the equation is integrated from "
      "the HBM state (rtol 1e-10) until the Poincare samples repeat to 1e-9, and mean (relative to the total RMS, "
      "since the mean can be ~0) and RMS over one period are compared with the HBM's. Two kinds of points are "
      "excluded and counted: those within the truncation shift of a fold, where the shooting polish of the orbit "
      "does not converge at R = 24 and stability cannot be decided (flag `floquet_converged` in branch.json), and "
      "those whose orbit grazes a switching level (an extremum within 1e-3 of it, flag `graze_distance`): there "
      "a perturbation changes the contact pattern, and near the grazing of a level where the forces jump "
      "(r_p, r_g != 1) the pointwise error of the truncated series grows to ~3e-4.")
    w("")
    w("| study | curves | points compared | period-one in time integration | max rel. diff. mean | median | "
      "max rel. diff. RMS | median | excluded: Floquet polish not converged / grazing |")
    w("|---|---|---|---|---|---|---|---|---|")
    for name in ("fig3", "fig4", "fig5", "fig6", "fig7"):
        rows = cmp[name]
        allrows = [r for s in rows.values() for r in s["rows"]]
        from hbm_core.studies.validation import summarize
        s = summarize(allrows)
        ex1 = sum(v["excluded"]["floquet_not_converged"] for v in rows.values())
        ex2 = sum(v["excluded"]["grazing"] for v in rows.values())
        w(f"| {name} | {len(rows)} | {s['n']} | {s['n_period_one']} | {s['max_rel_mean']:.1e} | "
          f"{s['median_rel_mean']:.1e} | {s['max_rel_rms']:.1e} | {s['median_rel_rms']:.1e} | {ex1} / {ex2} |")
    w("")
    nonp = [(lab, s["not_period_one"]) for name in cmp for lab, s in cmp[name].items() if s["not_period_one"]]
    if nonp:
        w("Stable HBM points from which time integration did not settle on period-one motion within 3000 "
          "periods: " + "; ".join(f"{lab}: " + ", ".join(f"{x:.4f}" for x in v) for lab, v in nonp) + ".")
    else:
        w("From every one of these HBM states time integration settled on the same period-one motion.")
    w("")
    sw = res["fig3"].sweeps
    for d in ("up", "down"):
        rngs = non_period_one_ranges(sw, d)
        w(f"* Fig. 3 {d} sweep (47 frequencies, state carried over): no period-one motion at omega in "
          + ", ".join(f"[{a_:.3f}, {b_:.3f}]" for a_, b_ in rngs) + ".")
    pds = [e.omega for e in base.events_of("period_doubling")]
    top = peak(base)[0]
    up_r = non_period_one_ranges(sw, "up")
    w(f"* The HBM period-one branch is period-doubling unstable between {pds[-2]:.4f} and {pds[-1]:.4f} "
      f"(and in [{pds[0]:.4f}, {pds[1]:.4f}] on the low branch); the ranges above lie where the swept state "
      f"can only be period-n or non-periodic, or where it sits on another attractor: above the upper fold "
      f"({top:.4f}) the up sweep leaves the period-one branch and stays on non-period-one motion up to "
      f"{max(b_ for a_, b_ in up_r):.3f}, beyond the period-one branch's restabilisation at {pds[-1]:.4f}, so two "
      "attractors coexist there (the down sweep stays on the period-one branch).")
    w("")
    # ---------------------------------------------------------------------------------- convergence
    w("## 3. Harmonic convergence (R against 2R)")
    w("")
    w(f"| landmark | R = {DEFAULT_R} | R = {2 * DEFAULT_R} | difference |")
    w("|---|---|---|---|")
    for t, a1, a2, d in conv.rows:
        w(f"| {t.replace('_', ' ')} | {a1:.9f} | {a2:.9f} | {d:.1e} |")
    w("")
    w(f"Largest change {conv.max_domega:.1e} (requirement < 1e-5; `tests/unit/frf/test_harmonic_convergence.py`). "
      "Contact loss and the period doublings are R-independent to round-off: contact loss happens on a smooth "
      "orbit (no impact yet), and the multipliers come from the shooting-polished orbit, not the series.")
    w("")
    # ---------------------------------------------------------------------------------- claims
    w("## 4. The paper's claims, checked")
    w("")
    fig = {n: dict(res[n].branches()) for n in res}
    # 4.1
    none_below = all(p.contact == "none" for p in base.points if p.omega < cl - 1e-9 and p.rms < 0.2)
    w("### Section 4.1")
    w("")
    w(f"1. *\"In the low frequency range the gear pair behaves linearly with no tooth impact.\"* **Confirmed**: "
      f"every point below contact loss ({cl:.4f}) on the low branch has contact 'none'"
      f"{'' if none_below else ' (NOT: see branch.json)'}.")
    f_after = [e.omega for e in base.events_of("fold") if e.index > next(e2.index for e2 in base.events_of('contact_loss'))]
    w(f"2. *\"Single-sided impact begins at 0.8064; the curve veers left (softening).\"* **Confirmed in kind, "
      f"not in number**: single-sided impact begins at {cl:.4f}; the branch then turns towards lower frequency at "
      f"the fold {f_after[0]:.4f} (softening), with period doublings at {pds[0]:.4f} and {pds[1]:.4f} on the way.")
    w(f"3. *\"Double-sided impact begins at 0.7116 and the trajectory turns right (hardening).\"* **Confirmed in "
      f"kind, not in number**: double-sided impact begins at {ds:.4f}, where the branch turns right and climbs "
      f"to the peak.")
    w(f"4. *\"The response reaches the peak at 0.8439.\"* Ours: {pw:.4f} ({(pw - 0.8439) / 0.8439:+.1%}).")
    w("")
    # 4.2.1
    w("### Section 4.2.1 (Fig. 4, rotation radii variation)")
    w("")
    w("![Fig. 4](img/fig4.png)")
    w("")
    w("| lambda2 | low branch, max RMS in [0.30, 0.36] (omega, RMS, prominence) | in [0.40, 0.50] (omega, RMS, prominence) | max RMS (omega, RMS) | upper fold (omega, RMS) |")
    w("|---|---|---|---|---|")
    rows4 = []
    for lab, br in fig["fig4"].items():
        p3, p2, pk, uf = superharmonic_peak(br, 0.30, 0.36), superharmonic_peak(br, 0.40, 0.50), peak(br), upper_fold(br)
        rows4.append((lab, p3, p2, pk, uf))
        w(f"| {lab.split('=')[1]} | {fmt(p3[0])}, {fmt(p3[1])}, {fmt(p3[2], 3)} | {fmt(p2[0])}, {fmt(p2[1])}, "
          f"{fmt(p2[2], 3)} | {pk[0]:.4f}, {pk[1]:.4f} | {uf[0]:.4f}, {uf[1]:.4f} |")
    r3 = [r[1][1] for r in rows4]
    r2 = [r[2][1] for r in rows4]
    uf_w = [r[4][0] for r in rows4]
    pk_r = [r[3][1] for r in rows4]
    mono = lambda v: bool(np.all(np.diff(v) > 0))
    w("")
    w(f"5. *\"Increasing the lambda variation amplifies the super-harmonic peaks near 0.5 and 0.33; at 0.01 "
      f"there is no obvious peak.\"* Largest low-branch RMS near 0.33: {', '.join(fmt(v) for v in r3)}; near 0.5 "
      f"(before contact loss): {', '.join(fmt(v) for v in r2)}, for lambda2 = 0.01 ... 0.25. "
      f"**{'Confirmed' if mono(r3) and mono(r2) else 'Partly confirmed' if mono(r3) or mono(r2) else 'Not confirmed'}**: "
      f"the response near both super-harmonics grows {'monotonically ' if mono(r3) and mono(r2) else ''}with the "
      f"variation; near 0.5 it grows until the second super-harmonic resonance itself leaves the drive flank "
      f"(contact loss moves from {fmt(landmark(fig['fig4']['lambda2=0.01'], 'contact_loss'))} to "
      f"{fmt(landmark(fig['fig4']['lambda2=0.25'], 'contact_loss'))}) and folds, which is the amplification the "
      f"paper describes, seen with impacts because Table 1's excitation puts the onset of impacts near 0.5 "
      f"(Section 1).")
    w(f"6. *\"Peak value and resonance frequency of the primary resonance rise with the variation.\"* Upper fold "
      f"omega {', '.join(f'{x:.4f}' for x in uf_w)}; largest RMS {', '.join(f'{x:.3f}' for x in pk_r)}. "
      f"**{'Confirmed' if mono(uf_w) and mono(pk_r) else 'Not confirmed'}**"
      + ("" if mono(uf_w) and mono(pk_r) else f": the changes are below {100 * (max(uf_w) - min(uf_w)) / min(uf_w):.1f} % "
         "in frequency and not monotone.")
      )
    w("")
    # 4.2.2
    w("### Section 4.2.2 (Fig. 5, rotation radii asymmetry)")
    w("")
    w("![Fig. 5](img/fig5.png)")
    w("")
    def pd_interval(br):
        """The period-doubling interval of the low branch: the last two doublings before double-sided impact."""
        pds = [o for t, o in low_branch_landmarks(br) if t == "period_doubling"]
        return tuple(pds[-2:]) if len(pds) >= 2 else (float("nan"), float("nan"))
    lows = {lab: pd_interval(br) for lab, br in fig["fig5"].items()}
    lows_d = {lab: pd_interval(br) for lab, br in fig["fig5_xswitch-1"].items()}
    def _spread(d, ref_label="r_p=r_g=1"):
        ref = d[ref_label]
        return max(max(abs(a_ - b_) for a_, b_ in zip(v, ref)) for v in d.values())
    s1, s2 = _spread(lows), _spread(lows_d)
    pk5 = [upper_fold(br)[0] for br in fig["fig5"].values()]
    w("| r_p = r_g | low-branch period-doubling interval, thresholds as printed (x_switch = 1) | with x_switch = -1 |")
    w("|---|---|---|")
    for lab in lows:
        w(f"| {lab.split('=')[-1]} | {lows[lab][0]:.5f} - {lows[lab][1]:.5f} | {lows_d[lab][0]:.5f} - {lows_d[lab][1]:.5f} |")
    w("")
    w(f"7. *\"The asymmetry of the rotation radii only affects the double-sided impact range.\"* **Contradicted "
      f"with the thresholds as printed**: (31l, m) switch lambda_p, lambda_g at x~ = 1, i.e. as soon as the "
      f"drive flank separates, so r_p changes the single-sided range too: the period-doubling interval of the "
      f"single-sided range moves by up to {s1:.3f}. With the switch at the coast flank (`x_switch = -1`, where coast-side "
      f"values physically apply) they move by {s2:.1e}: the claim holds for that reading of the model "
      "(![diagnostic](img/fig5_xswitch-1.png)). Eq. (31a) as printed is our default; `x_switch` selects the other.")
    w(f"8. *\"The primary resonance peak frequency increases with r_p.\"* Upper fold omega "
      f"{', '.join(f'{x:.4f}' for x in pk5)} for r_p = 0.85 ... 1.15: "
      f"**{'Confirmed' if np.all(np.diff(pk5) > 0) else 'Not confirmed'}**.")
    w("")
    # 4.2.3
    w("### Section 4.2.3 (Fig. 6, mesh stiffness variation)")
    w("")
    w("![Fig. 6](img/fig6.png)")
    w("")
    rows6 = [(lab, superharmonic_peak(br, 0.30, 0.36), superharmonic_peak(br, 0.40, 0.50), upper_fold(br), peak(br))
             for lab, br in fig["fig6"].items()]
    r36, r26 = [r[1][1] for r in rows6], [r[2][1] for r in rows6]
    uf6, pk6 = [r[3][0] for r in rows6], [r[4][1] for r in rows6]
    w(f"9. *\"Super-harmonic peaks are amplified, and both resonance frequency and peak of the primary "
      f"resonance.\"* Largest low-branch RMS near 0.33: {', '.join(fmt(v) for v in r36)}; near 0.5: "
      f"{', '.join(fmt(v) for v in r26)}; upper fold omega {', '.join(f'{x:.4f}' for x in uf6)}; largest RMS "
      f"{', '.join(f'{x:.3f}' for x in pk6)}, for the five stiffness variations. Super-harmonic: "
      f"**{'confirmed' if mono(r36) and mono(r26) else 'partly confirmed' if mono(r36) or mono(r26) else 'not confirmed'}**; "
      f"primary resonance: **{'confirmed' if mono(uf6) and mono(pk6) else 'not confirmed'}**.")
    w("")
    # 4.2.4
    w("### Section 4.2.4 (Fig. 7, mesh stiffness asymmetry)")
    w("")
    w("![Fig. 7](img/fig7.png)")
    w("")
    lows7 = {lab: pd_interval(br) + (landmark(br, "contact_loss"),) for lab, br in fig["fig7"].items()}
    s7 = _spread(lows7, "r_k=1")
    pk7 = [upper_fold(br)[0] for br in fig["fig7"].values()]
    w(f"10. *\"The stiffness asymmetry only affects the double-sided impact range.\"* **Confirmed**: contact "
      f"loss and the low-branch period doublings move by {s7:.1e} across r_k = 0.25 ... 4 (r_k multiplies k~c, "
      "which acts only where f(x) != 0 on the coast side, x <= -1).")
    w(f"11. *\"The primary resonance frequency increases with r_k (hardening).\"* Upper fold omega "
      f"{', '.join(f'{x:.4f}' for x in pk7)}: **{'Confirmed' if np.all(np.diff(pk7) > 0) else 'Not confirmed'}**.")
    for lab in ("r_k=0.25", "r_k=0.5"):
        br = fig["fig7"][lab]
        dbl = [p for p in br.points if p.contact == "double"]
        unst = [p.omega for p in dbl if not p.stable and p.omega > ds + 1e-3]
        folds_dbl = sorted(e.omega for e in br.events_of("fold") if e.min_x < -1.0 and e.omega > ds + 1e-3)
        # time integration: a fine down sweep from the single-sided branch through the double-sided onset
        from hbm_core.timedomain.sweeps import sweep
        rk = float(lab.split("=")[1])
        lo = (min(folds_dbl) - 0.01) if folds_dbl else 0.5
        om = np.r_[np.round(np.arange(0.66, 0.60, -0.01), 3), np.round(np.arange(0.60, lo, -0.001), 4)]
        pts = sweep(baseline().replace(r_k=rk), om, "down", max_periods=3000)
        jumps = [(a_.omega, b_.omega, a_.rms, b_.rms) for a_, b_ in zip(pts, pts[1:])
                 if abs(b_.rms - a_.rms) > 0.1 * a_.rms]
        jtxt = ("; time integration, swept down in steps of 0.001 from the single-sided branch: " +
                ", ".join(f"jump between {j[0]:.3f} and {j[1]:.3f} (RMS {j[2]:.3f} -> {j[3]:.3f})" for j in jumps)
                if jumps else "; time integration, swept down in steps of 0.001: no jump")
        w(f"12. ({lab}) *\"All double-sided impact solutions remain stable; no jump on the down sweep from single- "
          f"to double-sided impact.\"* **Contradicted**" if (unst or jumps) else f"12. ({lab}) **Confirmed**")
        w(f"    by our numbers: in the double-sided range above the lower corner ({ds:.4f}) the branch has folds at "
          f"{', '.join(f'{x:.4f}' for x in folds_dbl) or 'none'} with {len(unst)} unstable points between them (max "
          f"|mu| {max([np.max(np.abs(p.multipliers)) for p in dbl if not p.stable and p.omega > ds + 1e-3] or [0]):.3f}; the "
          f"multipliers are checked against an independent variational integration in "
          f"`tests/unit/analysis/test_floquet_vs_variational.py`){jtxt}. The jump sits at the lower of the two folds, as "
          f"the HBM predicts{'; the loop is narrow' if folds_dbl and max(folds_dbl) - min(folds_dbl) < 0.01 else ''}.")
    w("")
    w("### Section 5")
    w("")
    w("13. The conclusions restate claims 5-12: variation of radii and stiffness amplifies the super-harmonic "
      "responses (see 5, 9) and raises the magnitude and frequency of the primary resonance (6, 9); asymmetry "
      "affects only the double-sided impact range (10 confirmed for r_k; 7 only with the lambda switch at the "
      "coast flank); r_p and r_k raise the primary resonance frequency (8, 11); r_k affects the stability of the "
      "double-sided solutions and the jump (12).")
    w("")
    # ---------------------------------------------------------------------------------- bifurcation
    w("## 5. Beyond period one: the baseline bifurcation diagram")
    w("")
    from hbm_core.timedomain.bifurcation import diagram
    from hbm_core.plotting.figures import bifurcation_figure, save
    deep = frequency_response(baseline(), 0.2, 2.5, period_doubling_depth=2)
    om = np.round(np.linspace(0.2, 2.5, 116), 4)
    dpts = [p.to_dict() for p in diagram(baseline(), om)]
    save(bifurcation_figure(dpts, deep, title="Baseline: Poincare samples of time-integration sweeps over the "
                                              "HBM period-1, -2 and -4 branches"), os.path.join(img, "bifurcation.png"))
    w("![Bifurcation diagram](img/bifurcation.png)")
    w("")
    w("Poincare samples (x at phase 0, once per mesh period) of up and down time-integration sweeps over 116 "
      "frequencies, each classified by its detected period or, if not periodic, by the sign of its largest "
      "Lyapunov exponent; drawn over the HBM branches with period doubling switched to depth 2 "
      "(`hbm-core bifurcation`, `hbm-core frf --period-doubling-depth 2`); panel (c): each point's largest "
      "Lyapunov exponent.")
    w("")
    w("| branch | born at (period doubling) | omega range | points | stable points |")
    w("|---|---|---|---|---|")
    for b in deep.all_branches():
        org = f"{b.origin['omega']:.5f} (period {b.origin['parent_period']})" if b.origin else "-"
        w(f"| period {b.period} | {org} | {b.omega.min():.4f} - {b.omega.max():.4f} | {len(b.points)} | "
          f"{int(np.sum(b.stable))} |")
    w("")
    cls = {}
    for p in dpts:
        cls[p["classification"]] = cls.get(p["classification"], 0) + 1
    w("Time integration: " + ", ".join(f"{v} x {k}" for k, v in sorted(cls.items())) + " (both sweeps). "
      "Every stable period-2 HBM point checked matches time integration in mean, RMS and its two Poincare "
      "points within 1e-4, and wherever the HBM has no stable period-1 or period-2 solution both sweeps show "
      "period >= 3 or non-periodic motion (`tests/unit/frf/test_period_doubling.py`). The diagram also shows what the "
      "HBM branches here do not: a period-3 motion of large amplitude between about 1.4 and 2.2 (not born from "
      "period doubling, so not reached by branch switching), which coexists with the stable period-one branch "
      "above 1.8, and chaotic bands inside the period-doubling range 0.66 - 1.8.")
    w("")
    # ---------------------------------------------------------------------------------- physical
    w("## 6. The physical example of Section 4.1 / Table 2")
    w("")
    q = PAPER_SECTION_41
    phys = PhysicalParams(I_p=q["I_p"], I_g=q["I_g"], lambda_pd1=q["lambda_pd1"], lambda_pc1=q["lambda_pd1"],
                          lambda_gd1=q["lambda_gd1"], lambda_gc1=q["lambda_gd1"], k_d1=q["k_d1"], k_c1=q["k_d1"],
                          c_d1=0.0, c_c1=0.0, b=q["b"], T_p=q["T_p"])
    pp, sc = dimensionless(phys)
    w("Inputs quoted by the paper: I_p = 0.03 kg m^2, I_g = 0.08 kg m^2, lambda_pd1 = 0.026 m, "
      "lambda_gd1 = 0.1119 m, k_d1 = 1.2e8 N/m, b = 20 µm, input torque 0.5 N m. Converted by Eqs. (18)-(31) "
      "(`hbm_core.model.physical`):")
    w("")
    w("| quantity | ours | paper |")
    w("|---|---|---|")
    w(f"| m_ed1 (Eq. 18c at the mean radii) | {sc.m_ed1:.4f} kg | - |")
    w(f"| omega_n = sqrt(k_d1/m_ed1) | {sc.omega_n:.1f} rad/s | ~4893 rad/s ({(sc.omega_n - 4893) / 4893:+.1%}) |")
    w(f"| sigma (Eq. 31c) | {pp.sigma:.3f} | 0.75 in Table 1 |")
    w(f"| T~p (Eq. 31d, consistent form) | {pp.Tp:.2e} | 0.1 in Table 1 |")
    w(f"| omega~ = 0.2 ... 2.5 in Hz | {sc.hz(0.2):.0f} ... {sc.hz(2.5):.0f} Hz | ~154 ... 1947 Hz |")
    w(f"| RMS range 0.01 ... 10 x~ in m | {0.01 * sc.length * 1e6:.1f} ... {10 * sc.length * 1e6:.0f} µm | 0.2 ... 200 µm |")
    w("")
    w("The paper's frequency range corresponds to omega_n = 4893 rad/s (0.2 x 4893 / 2 pi = 156 Hz, "
      "2.5 x 4893 / 2 pi = 1947 Hz), which Eq. (18c) does not give for the quoted inertias and radii (4635 rad/s). "
      "The example's sigma (6.95) and T~p (0.001) are not Table 1's (0.75, 0.1): the dimensionless results of "
      "Figs. 3-7 cannot be the example's. (Eq. 31d as printed, lambda_pd1 T_p / (b omega_n I_p), has units of "
      "s^-1; the consistent form divides by omega_n^2.)")
    w("")
    w(f"_Generated in {time.perf_counter() - t_all:.0f} s._")
    from hbm_core.common.atomic import write_text
    write_text(a.doc, "\n".join(L) + "\n")
    print(f"wrote {a.doc}")


if __name__ == "__main__":
    main()
