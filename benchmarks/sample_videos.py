"""The bundled sample_videos through the whole chain, against the truth files (issue 15).

The numbers docs/compare.md and docs/camera.md quote for ``sample_videos`` (15 synthetic drops
of the synthetic camera: dry, 200 and 500 um at 4.5 mPa s, 200 um at 20 and 50 mPa s), each
from one of these commands, run as a user runs them (subprocesses of the ``wetimpact`` CLI):

1. ``wetimpact run sample_videos --out OUT/run --no-progress``: every drop's e_n, v, rupture
   time and stuck flag against its ``drop_NNN.truth.json``; compare with the paper's defaults
   (compare.csv: inside the measured 95 % CI, residuals);
2. ``wetimpact compare OUT/fit --fit cutoff_gap --no-figures --no-progress`` on a copy of that
   folder: the fitted h_r, chi2 and rms e_n residual before and after (compare.json);
3. ``wetimpact compare OUT/models --models paper,stokes,master,dem --no-figures --no-progress``
   on another copy: compare_models.csv and the command's wall time.

    python benchmarks/sample_videos.py [--out DIR]

writes benchmarks/results/sample_videos.md and sample_videos.csv (one row per drop). ~1 min on
this shared 2-core machine (the run ~37 s, the fit ~5 s, the models ~18 s).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
SAMPLES = ROOT / "sample_videos"
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))
from reader_common import markdown_table  # noqa: E402

MODELS = "paper,stokes,master,dem"


def wetimpact(*args: str) -> tuple[float, str]:
    """Run the CLI (the installed one, else this interpreter's); wall time and stdout."""
    exe = shutil.which("wetimpact")
    cmd = [exe, *args] if exe else [sys.executable, "-c", "from restitution.cli import main; main()", *args]
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"wetimpact {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return wall, done.stdout


def _truth(path: str) -> dict:
    p = Path(path)
    return json.loads(p.with_name(p.name.split(".")[0] + ".truth.json").read_text())


def per_drop(run: Path) -> pd.DataFrame:
    """drops.csv beside each drop's truth."""
    drops = pd.read_csv(run / "drops.csv")
    rows = []
    for d in drops.itertuples(index=False):
        t = _truth(d.path)
        stuck_true = bool(t["stuck"])
        t_rup = t["t_rupture_s"]
        rows.append({
            "video": d.video, "condition": d.condition, "status": d.status,
            "e_n": d.e_n, "e_n_true": t["e_n"], "e_n_abs_err": abs(d.e_n - t["e_n"]),
            "e_n_err": d.e_n_err, "v_impact_m_s": d.v_impact_m_s, "v_true_m_s": t["v_impact_m_s"],
            "v_abs_err_m_s": abs(d.v_impact_m_s - t["v_impact_m_s"]),
            "t_rupture_err_ms": (d.t_rupture_ms - t_rup * 1e3) if (t_rup is not None and not stuck_true
                                                                  and not bool(d.stuck)) else math.nan,
            "stuck": bool(d.stuck), "stuck_true": stuck_true,
            "a_approach_pull": (d.a_approach_m_s2 - 9.80665) / d.a_approach_err_m_s2,
        })
    return pd.DataFrame(rows)


def truth_facts() -> list[str]:
    """What the camera drew, from the per-frame truth: the drawn and the model's neck over the
    last 5 bridge frames of the 200 um, 4.5 mPa s drops (pinch-off); how far the exposure-mean
    centre lies from the mid-exposure one."""
    lines = []
    for f in sorted((SAMPLES / "h200um_eta4.5mPas_v2.36").glob("drop_*.truth.csv")):
        t = pd.read_csv(f)
        b = t[t["bridge"].astype(bool)].tail(5)
        lines.append(f"- {f.parent.name}/{f.name}: last 5 bridge frames, drawn neck "
                     + " -> ".join(f"{v:.0f}" for v in b["neck_px"]) + " px, the model's "
                     + " -> ".join(f"{v:.0f}" for v in b["neck_model_px"]) + " px")
    offsets = []
    for f in sorted(SAMPLES.glob("*/drop_*.truth.csv")):
        t = pd.read_csv(f)
        d = (t["row_px"] - t["row_mean_px"]).abs()
        offsets.append((float(d.max()), t["phase"][d.idxmax()], f"{f.parent.name}/{f.name}"))
    worst = max(offsets)
    lines.append(f"- |row_px - row_mean_px| (mid-exposure vs exposure-mean centre) over the {len(offsets)} drops: "
                 f"at most {worst[0]:.3g} px ({worst[2]}, a {worst[1]} frame); below 0.02 px in "
                 f"{sum(o[0] < 0.02 for o in offsets)} of them")
    return lines


def _f(x: float, digits: int = 4) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, help="work folder (default: a temporary one, removed)")
    args = ap.parse_args(argv)
    work = args.out or Path(tempfile.mkdtemp(prefix="wetimpact_sv_"))
    run, fit, models = work / "run", work / "fit", work / "models"
    for d in (run, fit, models):
        shutil.rmtree(d, ignore_errors=True)

    t_run, _ = wetimpact("run", str(SAMPLES), "--out", str(run), "--no-progress")
    drops = per_drop(run)
    compare = pd.read_csv(run / "compare.csv")
    shutil.copytree(run, fit)
    shutil.copytree(run, models)
    t_fit, _ = wetimpact("compare", str(fit), "--fit", "cutoff_gap", "--no-figures", "--no-progress")
    fit_info = json.loads((fit / "compare.json").read_text())["fit"]
    fit_compare = pd.read_csv(fit / "compare.csv")
    t_models, _ = wetimpact("compare", str(models), "--models", MODELS, "--no-figures", "--no-progress")
    ranked = pd.read_csv(models / "compare_models.csv")

    ok = drops[drops["status"] == "ok"]
    rebound = ok[~ok["stuck_true"]]
    wet_rebound = rebound[rebound["t_rupture_err_ms"].notna()]
    lines = [
        "# sample_videos through the whole chain, against the truth",
        "",
        f"`python benchmarks/sample_videos.py` ({platform.python_version()}, {os.cpu_count()} cores; "
        "every number of this file from this run). The 15 drops of `sample_videos/` (synthetic "
        "camera, 3 drops a condition) against their `drop_NNN.truth.json`.",
        "",
        f"## 1. `wetimpact run sample_videos --out OUT/run --no-progress` ({t_run:.1f} s wall)",
        "",
        f"- drops ok: {len(ok)} of {len(drops)}; stuck as in the truth: "
        f"{int((drops['stuck'] == drops['stuck_true']).sum())} of {len(drops)} "
        f"({int(drops['stuck_true'].sum())} stuck in the truth, {int(drops['stuck'].sum())} measured stuck)",
        f"- |e_n - e_true| over the {len(ok)} drops: median {_f(ok['e_n_abs_err'].median(), 3)}, "
        f"max {_f(ok['e_n_abs_err'].max(), 3)}; over the {len(rebound)} that rebound: median "
        f"{_f(rebound['e_n_abs_err'].median(), 3)}, max {_f(rebound['e_n_abs_err'].max(), 3)}",
        f"- reported e_n_err of the drops that rebound: {_f(rebound['e_n_err'].min(), 3)} to "
        f"{_f(rebound['e_n_err'].max(), 3)}; |e_n - e_true| / e_n_err at most "
        f"{_f((rebound['e_n_abs_err'] / rebound['e_n_err']).max(), 3)}",
        f"- |v - v_true| at most {_f(ok['v_abs_err_m_s'].max(), 3)} m/s "
        f"({_f(100 * (ok['v_abs_err_m_s'] / ok['v_true_m_s']).max(), 3)} %)",
        f"- rupture time minus the truth over the {len(wet_rebound)} wet drops that rebound: "
        f"{_f(wet_rebound['t_rupture_err_ms'].min(), 3)} to {_f(wet_rebound['t_rupture_err_ms'].max(), 3)} ms "
        f"(late in {int((wet_rebound['t_rupture_err_ms'] > 0).sum())} of {len(wet_rebound)}; "
        f"a frame is {1e3 / 4000:.2f} ms)",
        f"- gravity pulls (a_approach - g) / sigma over the {len(ok)} drops: standard deviation "
        f"{_f(ok['a_approach_pull'].std(ddof=1), 3)}",
        "",
        "compare with the paper's defaults (compare.csv of that run):",
        "",
    ]
    resid = compare["e_n_mean"] - compare["e_n_sim"]
    table = compare.assign(
        ci_half_width=(compare["e_n_ci_high"] - compare["e_n_ci_low"]) / 2, residual=resid)
    cols = ["layer_thickness_mm", "viscosity_mPas", "n_ok", "v_impact_m_s", "e_n_mean", "e_n_ci_low", "e_n_ci_high",
            "ci_half_width", "e_n_sim", "residual", "inside_ci", "stuck_fraction", "stuck_sim"]
    lines += [markdown_table(table[cols].map(lambda v: _f(v) if isinstance(v, float) else v)), ""]
    lines += [
        f"- simulated e_n inside the measured 95 % CI: {int(compare['inside_ci'].sum())} of {len(compare)} "
        f"conditions; rms residual {_f(float(np.sqrt(np.mean(resid**2))), 3)}",
        "",
        f"## 2. `wetimpact compare OUT/fit --fit cutoff_gap --no-figures --no-progress` ({t_fit:.1f} s wall)",
        "",
    ]
    for name, f in fit_info["fitted"].items():
        lines.append(f"- {name}: {_f(f['value'], 3)} ± {_f(f['stderr'], 3)} {f['unit']} (start {_f(f['start'])})")
    lines += [
        f"- chi2 {_f(fit_info['chi2_before'], 3)} -> {_f(fit_info['chi2_after'], 3)}; rms e_n residual "
        f"{_f(fit_info['rms_e_n_before'], 3)} -> {_f(fit_info['rms_e_n_after'], 3)}; {fit_info['message']}",
        "",
        "compare.csv with the fitted model:",
        "",
    ]
    fresid = fit_compare["e_n_mean"] - fit_compare["e_n_sim"]
    ftable = fit_compare.assign(residual=fresid)
    lines += [markdown_table(ftable[["layer_thickness_mm", "viscosity_mPas", "e_n_mean", "e_n_sim", "residual",
                                     "inside_ci"]].map(lambda v: _f(v) if isinstance(v, float) else v)), ""]
    lines += [
        f"## 3. `wetimpact compare OUT/models --models {MODELS} --no-figures --no-progress` "
        f"({t_models:.1f} s wall)",
        "",
        f"{len(compare)} conditions; compare_models.csv:",
        "",
        markdown_table(ranked[["rank", "model", "fitted", "n_fitted", "chi2", "weighted_rms", "rms_e_n", "aic",
                               "loco_rms_e_n", "loco_weighted_rms"]].map(
            lambda v: _f(v) if isinstance(v, float) else v)),
        "",
        "## The truth files themselves",
        "",
        *truth_facts(),
        "",
        "## Every drop",
        "",
        markdown_table(drops.map(lambda v: _f(v) if isinstance(v, float) else v)),
        "",
    ]
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "sample_videos.md").write_text("\n".join(lines))
    drops.to_csv(RESULTS / "sample_videos.csv", index=False)
    print("\n".join(lines[:40]))
    if args.out is None:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
