"""Your own specimen: from a node-map file to a detected crack with its uncertainty, in mm,
with a grip (issue 21).

:func:`compute` makes the page's external data and runs the commands a user types:

1. :func:`node_map`: the reference FE of the example specimen (``holocrack/data/examples``,
   a 100 x 150 x 2 mm aluminium plate in a clamped jaw pulled by 8 kN above a fixed jaw)
   with the page's crack, at the nodes of a camera's field of view, written as an external
   code writes a node map (:func:`write_node_map`: ``;``-separated, ``#`` comment lines,
   the origin at the plate's lower-left corner, strains in per cent, the tensor shear);
2. ``holocrack import`` selects a grid of sensors from it into the sensor CSV;
3. :func:`detection`: ``holocrack detect --data ... --problem ... --noise ... --json`` on
   that CSV with the specimen's problem JSON, and again with the plate mistaken for one
   under a uniform tension (the grips ignored: the same force as a traction).

The FE and both detections are page records (:func:`~holocrack.companion.page_store.stored`).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
from scipy import stats

from ...fem import solve
from ...io import read_sensors
from ...problem import Crack
from ...specimen_cases import example, example_file
from ..figure import Figure
from ..page_store import stored

__all__ = ["FIGURE", "compute", "design_check", "detection", "import_sensors", "node_map",
           "outcome_table", "reported", "specimen_figure", "write_node_map"]

FIGURE = Figure(
    "specimen",
    paper={
        "plate": "grips_force",
        "crack": [12.0, 8.0, -14.0, -4.0],
        "view": [5.0, 10.0],
        "spacing": 2.5,
        "grid": [6, 6],
        "noise": 0.01,
        "seed": 0,
        "fe_mesh": None,
        "max_generations": None,
        "posterior": True,
        "design_sensors": 10,
        "design_cracks": 12,
        "checks": 4,
    },
    # a coarse FE, a coarser map, a short search and no sampler; a small design check
    quick={"spacing": 5.0, "fe_mesh": [0.05, 2e-3], "max_generations": 8, "posterior": False,
           "design_cracks": 3, "checks": 1},
    # an FE solve (40 s) and two detections with their posteriors (about 2 min each)
    fresh_s=300,
    files=("specimen",),
    numbers="specimen",
    book_figures=("specimen",),
)

#: The level of the regions, and the chi-square quantiles of a tip (2 degrees of freedom,
#: the drawn ellipses) and of both (4, whether the truth is inside).
LEVEL = 0.95
REGION_2, REGION_4 = float(stats.chi2.ppf(LEVEL, 2)), float(stats.chi2.ppf(LEVEL, 4))
#: The example problem JSON of each page case: the specimen, and the plate mistaken for one
#: under uniform tension (the jaw's force over the edge's cross-section).
PROBLEMS = ("grips_force", "grips_as_tension")


def node_map(plate: str, crack: list[float], view: list[float], spacing: float,
             fe_mesh: list[float] | None) -> dict:
    """The reference FE's strains (engineering shear) at the nodes of a regular grid of
    ``spacing`` mm over the plate less ``view`` mm at the sides and at the jaws, the nodes on
    the crack left out: ``{"x", "y", "strains"}`` in the plate's centred coordinates (mm)."""
    p = example(plate)
    c = Crack.from_array(crack)
    mesh = {} if fe_mesh is None else {"h_boundary": fe_mesh[0] * p.L, "h_tip": fe_mesh[1] * p.L}
    sol = solve(p, c, **mesh)
    x = np.arange(-p.L + view[0], p.L - view[0] + 1e-9, spacing)
    y = np.arange(-p.H + view[1], p.H - view[1] + 1e-9, spacing)
    z = (x[None, :] + 1j * y[:, None]).ravel()
    z = z[c.distance(z) > 1e-6 * p.L]
    return {"x": z.real, "y": z.imag, "strains": sol.at(z)[0]}


def write_node_map(path: Path, nodes: dict, origin: tuple[float, float]) -> None:
    """The nodes as an external code exports them: ``;``-separated, ``#`` comments, positions
    from the lower-left corner ``origin`` away from the centre, strains in per cent with the
    tensor shear ``eps_xy = gamma_xy / 2``."""
    lines = ["# node export of a plane-stress FE model, 100 x 150 x 2 mm, clamped grip on top",
             "# lengths in mm, strains in %, shear as the tensor component",
             "X [mm];Y [mm];E11 [%];E22 [%];E12 [%]"]
    for x, y, (exx, eyy, gxy) in zip(nodes["x"], nodes["y"], nodes["strains"]):
        lines.append(f"{x + origin[0]:.4f};{y + origin[1]:.4f};{100 * exx:.9e};"
                     f"{100 * eyy:.9e};{50 * gxy:.9e}")
    path.write_text("\n".join(lines) + "\n")


def _cli(args: list[str]) -> tuple[int, str]:
    """``python -m holocrack`` with ``args`` in this process: its status and stdout."""
    from ...cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        status = main(args)
    return status, out.getvalue()


def import_sensors(nodemap: Path, csv: Path, origin: tuple[float, float],
                   grid: list[int]) -> tuple[list[str], str]:
    """``holocrack import`` of the node map into the sensor CSV: the command and its output."""
    command = ["import", str(nodemap), "--out", str(csv), "--sep", ";", "--strain-unit",
               "percent", "--shear", "tensor", "--origin", f"{origin[0]:g},{origin[1]:g}",
               "--grid", str(grid[0]), str(grid[1])]
    status, text = _cli(command)
    if status != 0:
        raise RuntimeError(f"holocrack {' '.join(command)} failed with status {status}")
    return command, text


def _mistaken(plate: str) -> dict:
    """The problem JSON of ``plate`` with its grips replaced by a uniform tension on top and
    bottom carrying the same force."""
    doc = json.loads(example_file(plate).read_text())
    force = doc["edges"]["top"]["grip"]["force"]
    doc["edges"] = {e: {"force": {"normal": force}} for e in ("top", "bottom")}
    return doc


def detection(sensors_csv: str, problem: dict, noise: float, seed: int,
              max_generations: int | None, posterior: bool) -> dict:
    """``holocrack detect --data <sensors_csv> --problem <problem> --noise <noise> --seed
    <seed> [--max-generations N] [--posterior] --json``: its outcome (a page record)."""
    with tempfile.TemporaryDirectory() as tmp:
        data, prob = Path(tmp) / "sensors.csv", Path(tmp) / "problem.json"
        data.write_text(sensors_csv)
        prob.write_text(json.dumps(problem))
        args = ["detect", "--data", str(data), "--problem", str(prob), "--noise", f"{noise:g}",
                "--seed", str(seed), "--json"]
        if max_generations is not None:
            args += ["--max-generations", str(max_generations)]
        if posterior:
            args.append("--posterior")
        status, text = _cli(args)
    if status != 0:
        raise RuntimeError(f"holocrack detect failed with status {status}")
    return json.loads(text)


def compute(p: SimpleNamespace, store: Path, out: Path) -> SimpleNamespace:
    """Everything the page shows for its settings ``p``: the node map written into ``out``,
    the import's command and output, both detections and the page's numbers."""
    plate = example(p.plate)
    origin = (plate.L, plate.H)
    nodes = stored(node_map, store, {k: getattr(p, k) for k in
                                     ("plate", "crack", "view", "spacing", "fe_mesh")})
    nodemap, csv = out / "specimen_nodemap.txt", out / "specimen_sensors.csv"
    write_node_map(nodemap, nodes, origin)
    command, imported = import_sensors(nodemap, csv, origin, p.grid)
    problems = {"grips_force": json.loads(example_file(p.plate).read_text()),
                "grips_as_tension": _mistaken(p.plate)}
    runs = {name: stored(detection, store, {"sensors_csv": csv.read_text(), "problem": doc,
                                            "noise": p.noise, "seed": p.seed,
                                            "max_generations": p.max_generations,
                                            "posterior": p.posterior})
            for name, doc in problems.items()}  # fmt: skip
    design = stored(design_check, store, {"plate": p.plate, "sensors": p.design_sensors,
                                          "cracks": p.design_cracks, "checks": p.checks,
                                          "noise": p.noise, "seed": p.seed, "fe_mesh": p.fe_mesh,
                                          "max_generations": p.max_generations})
    r = SimpleNamespace(plate=plate, nodes=nodes, imported=imported, problems=problems, design=design,
                        runs=runs, crack=Crack.from_array(p.crack), sensors=read_sensors(csv),
                        noise=p.noise, design_cracks=p.design_cracks,
                        command=[Path(a).name if "/" in a else a for a in command])
    r.numbers, r.texts = _numbers(r)
    return r


def design_check(plate: str, sensors: int, cracks: int, checks: int, noise: float, seed: int,
                 fe_mesh: list[float] | None, max_generations: int | None) -> dict:
    """``holocrack design``'s layout of ``sensors`` on the specimen (from ``cracks`` random
    design cracks) against experiment I's layout stretched to the plate: the median
    linearised tip spread (mm) of each over ``cracks`` other random cracks at ``noise``, and,
    for the first ``checks`` of those, the tip error (mm) of a GA-Trefftz detection on the
    reference FE's strains with that noise at each layout."""
    from ...design import candidate_grid, design_cracks, propose, tip_spread
    from ...detection import detect
    from ...experiments import experiment
    from ...objective import add_noise
    from ...problem import Problem, Sensors
    from ...problem_io import read_problem
    from ...stops import StopRules

    p, search, _ = read_problem(example_file(plate))
    proposed = propose(p, search, sensors, design_cracks(search, cracks, seed), candidate_grid(p))
    z1 = experiment(1, load_data=False).problem.sensors.z
    layouts = {"design": proposed, "experiment I": z1.real * p.L + 1j * z1.imag * p.H}
    others = design_cracks(search, cracks, seed + 1)
    out = {"sensors": [[float(z.real), float(z.imag)] for z in proposed], "spread": {},
           "errors": {name: [] for name in layouts}}
    mesh = {} if fe_mesh is None else {"h_boundary": fe_mesh[0] * p.L, "h_tip": fe_mesh[1] * p.L}
    for name, z in layouts.items():
        out["spread"][name] = float(np.nanmedian(tip_spread(p, search, z, others, noise)))
    for k, crack in enumerate(others[:checks]):
        sol = solve(p, crack, **mesh)
        for name, z in layouts.items():
            problem = Problem(p, Sensors(z), search)
            data = add_noise(sol.at(z)[0], noise, np.random.default_rng(seed + k))
            limit = {} if max_generations is None else {"max_generations": max_generations}
            run = detect(data, problem, "ga-trefftz", seed + k, refine=True,
                         stops=StopRules(noise=noise), **limit)
            found, _ = reported(run.outcome)
            out["errors"][name].append(_tip_error(crack, found))
    return out


def reported(run: dict) -> tuple[Crack, np.ndarray | None]:
    """The crack a detection reports (refined when it was) and its tips' covariance (4, 4)
    (``None`` where it is not identifiable)."""
    ref = run.get("refined") or run
    crack = Crack(complex(ref["x_plus"], ref["y_plus"]), complex(ref["x_minus"], ref["y_minus"]))
    unc = (run.get("refined") or {}).get("uncertainty") or {}
    return crack, (np.asarray(unc["cov"]) if unc.get("identifiable") else None)


def _inside(truth: Crack, crack: Crack, cov: np.ndarray | None) -> tuple[bool, float]:
    """Whether the true tips lie in the :data:`LEVEL` region (the chi-square quantile of 4
    degrees of freedom, either tip order) and their squared Mahalanobis distance."""
    if cov is None:
        return False, math.nan
    t = truth.as_array()
    d2 = min(float(d @ np.linalg.solve(cov, d)) for d in
             (t - crack.as_array(), t[[2, 3, 0, 1]] - crack.as_array()))
    return d2 <= REGION_4, d2


def _tip_error(truth: Crack, crack: Crack) -> float:
    """The larger distance of a reported tip from its true tip (mm), in the better order."""
    a, b = truth, crack
    return min(max(abs(a.tip_plus - b.tip_plus), abs(a.tip_minus - b.tip_minus)),
               max(abs(a.tip_plus - b.tip_minus), abs(a.tip_minus - b.tip_plus)))


def _design_verdict(errors: dict[str, list[float]]) -> dict[str, str]:
    """In how many checks the proposed layout's detection is the closer, with a one-sided
    sign test, and whether that confirms the smaller spread (p < 0.05)."""
    n = len(errors["design"])
    wins = sum(a < b for a, b in zip(errors["design"], errors["experiment I"]))
    p = stats.binomtest(wins, n, 0.5, alternative="greater").pvalue
    return {"design_wins": f"{wins} of {n} (a sign test's p = {p:.2f})",
            "design_verdict": "confirm" if p < 0.05 else f"do not resolve, at {n} cracks,"}


def _numbers(r: SimpleNamespace) -> tuple[dict, dict]:
    plate = r.problems["grips_force"]["plate"]
    d = r.design
    numbers = {"map_nodes": len(r.nodes["x"]), "sensors": r.sensors.n, "level_pct": 100 * LEVEL,
               "region_4": REGION_4, "design_sensors": len(d["sensors"]),
               "design_spread_mm": d["spread"]["design"], "exp1_spread_mm": d["spread"]["experiment I"],
               "design_spread_ratio": d["spread"]["design"] / d["spread"]["experiment I"],
               "checks": len(d["errors"]["design"]),
               "design_error_median_mm": float(np.median(d["errors"]["design"])),
               "exp1_error_median_mm": float(np.median(d["errors"]["experiment I"])),
               "design_cracks": r.design_cracks}
    texts = {"import_command": "holocrack " + " ".join(r.command), "noise_text": f"{r.noise:g}",
             "plate_text": f"{plate['width']:g} x {plate['height']:g} x {plate['thickness']:g} mm",
             **_design_verdict(d["errors"])}
    for name, run in r.runs.items():
        crack, cov = reported(run)
        inside, d2 = _inside(r.crack, crack, cov)
        adequacy = run["adequacy"]
        numbers |= {f"{name}_error_mm": _tip_error(r.crack, crack), f"{name}_chi2": adequacy["chi2"],
                    f"{name}_dof": adequacy["dof"], f"{name}_p": adequacy["p_value"],
                    f"{name}_d2": d2, f"{name}_cpu_s": run["cpu_seconds"] + sum(
                        (run.get(part) or {}).get("cpu_seconds", 0.0)
                        for part in ("refined", "posterior"))}  # fmt: skip
        texts |= {f"{name}_adequacy": adequacy["message"],
                  f"{name}_first": (run["warnings"] or ["no warning"])[0],
                  f"{name}_inside": "inside" if inside else "outside"}
    return numbers, texts


def outcome_table(r: SimpleNamespace) -> pd.DataFrame:
    """Per detection: the problem it was given, the reported tips, their error, the fit's
    chi-square, whether the truth is in the 95 % region, and the CPU seconds."""
    rows = []
    for name, run in r.runs.items():
        crack, _ = reported(run)
        n = r.numbers
        rows.append({
            "problem": {"grips_force": "clamped and fixed jaws",
                        "grips_as_tension": "tension (grips ignored)"}[name],
            "reported z+": f"({crack.tip_plus.real:.2f}, {crack.tip_plus.imag:.2f})",
            "reported z-": f"({crack.tip_minus.real:.2f}, {crack.tip_minus.imag:.2f})",
            "tip error (mm)": f"{n[f'{name}_error_mm']:.3g}",
            "chi2 / dof": f"{n[f'{name}_chi2']:.4g} / {n[f'{name}_dof']:.0f}",
            "p": f"{n[f'{name}_p']:.3g}",
            "95 % semi-axes of z+ (mm)": _semi_axes(run),
            "truth in 95 % region": r.texts[f"{name}_inside"],
            "CPU s": f"{n[f'{name}_cpu_s']:.0f}",
        })  # fmt: skip
    return pd.DataFrame(rows)


def _semi_axes(run: dict) -> str:
    """The semi-axes of the refined ``z+``'s 95 % ellipse, or why there is none."""
    unc = (run.get("refined") or {}).get("uncertainty") or {}
    if not unc.get("identifiable"):
        return "not identifiable"
    major, minor, _ = unc["ellipses_95"][0]
    return f"{major:.3g} x {minor:.3g}"


def specimen_figure(r: SimpleNamespace):
    """Per case (the specimen in its grips, and mistaken for a plate under tension): the
    plate in mm, its jaws, the map's nodes, the sensors, the true crack and the reported one
    with the 95 % region of each tip."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    from ..plotting import draw_crack

    L, H = r.plate.L, r.plate.H
    titles = {"grips_force": "(a) the specimen's problem: clamped jaw above a fixed one",
              "grips_as_tension": "(b) the grips mistaken for a uniform tension"}
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 5.6))
    for ax, (name, run) in zip(axes, r.runs.items()):
        ax.plot([-L, L, L, -L, -L], [-H, -H, H, H, -H], "k-", lw=1.0)
        if name == "grips_force":
            for y in (H, -H):
                ax.fill_between([-L, L], y, y + math.copysign(6.0, y), color="0.6", lw=0)
        else:
            for x in np.linspace(-0.8 * L, 0.8 * L, 5):
                for y in (H, -H):
                    ax.annotate("", (x, y + math.copysign(9.0, y)), (x, y),
                                arrowprops={"arrowstyle": "->", "lw": 0.8})
        ax.plot(r.nodes["x"], r.nodes["y"], ".", color="0.8", ms=1.0, zorder=1)
        z = r.sensors.z
        ax.plot(z.real, z.imag, "x", color="#d62728", ms=5, mew=1.2, zorder=4)
        draw_crack(ax, r.crack, "#f0a000", lw=5, zorder=2)
        crack, cov = reported(run)
        draw_crack(ax, crack, "k", lw=1.4, zorder=5)
        if cov is not None:
            for k in (0, 2):
                w, v = np.linalg.eigh(cov[k:k + 2, k:k + 2])
                angle = math.degrees(math.atan2(v[1, 1], v[0, 1]))
                ax.add_patch(Ellipse(crack.as_array()[k:k + 2], *(2 * np.sqrt(REGION_2 * w[::-1])),
                                     angle=angle, fill=False, color="k", lw=0.8, zorder=6))
        ax.set_aspect("equal")
        ax.set_xlim(-L - 8, L + 8)
        ax.set_ylim(-H - 12, H + 12)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(titles[name], fontsize=9)
    axes[0].plot([], [], "x", color="#d62728", label="sensors (imported)")
    axes[0].plot([], [], "-", color="#f0a000", lw=5, label="true crack")
    axes[0].plot([], [], "k-", label="reported crack, 95 % region of each tip")
    fig.legend(loc="lower center", ncol=3, fontsize=8)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig
