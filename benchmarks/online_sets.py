"""Where online options terminate, against the offline options of the same seed (issue 11's
diagnostics): both read back from the runs' saved options, evaluated on the same probe states.

The probe states are 100 uniformly random walks of 1000 steps from the start (a fixed
generator per seed): what the behaviour reaches. Per online option: the share of the probe
states in its set, the set's centroid (x, y), and its overlap with each offline option's set
(Jaccard, |A & B| / |A | B|). The figure shades each set over the map (at zero velocity, and
in PointMaze at zero heading), online above, offline below, for one seed. `--task` is pinball
(Pinball's medium map) or maze (PointMaze, whose offline options live in point-offline).
Without `--offline`, the online sets alone: shares, centroids and the figure's top row.

    python benchmarks/online_sets.py --online runs/pinball-online --offline runs/pinball-offline \
        --seeds 0 1 2 3 4 --out docs/results/online_sets.json --plot docs/results/online/sets.png
    python benchmarks/online_sets.py --task maze --online runs/point-online \
        --offline runs/point-offline --online-agent dco-online-3-bc --offline-agent dco-3-bridge \
        --out docs/results/online_sets_maze.json --plot docs/results/online/sets_maze.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import report  # noqa: E402


def run_dir(root: Path, agent: str, seed: int) -> Path:
    """The finished run of `agent` and `seed` in a sweep's results."""
    from covering.experiments import load_results

    for run in load_results(root).runs:
        if run["labels"].get("agent") == agent and run["seed"] == seed:
            return run["dir"]
    raise SystemExit(f"{root} has no finished {agent} run of seed {seed}: run the sweep first")


def jaccard(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else float("nan")


def compare_sets(online: tuple, offline: tuple, probe: np.ndarray) -> list[dict]:
    """Per online option: its share of the probe states, its centroid, and its Jaccard overlap
    with each offline option (the best one named)."""
    offline_sets = [np.asarray(o.termination(probe), dtype=bool) for o in offline]
    rows = []
    for i, option in enumerate(online):
        in_set = np.asarray(option.termination(probe), dtype=bool)
        overlaps = [jaccard(in_set, other) for other in offline_sets]
        best = int(np.nanargmax(overlaps)) if overlaps and not np.all(np.isnan(overlaps)) else -1
        centroid = probe[in_set, :2].mean(axis=0) if in_set.any() else np.full(2, np.nan)
        rows.append({"option": i + 1, "share": float(in_set.mean()),
                     "centroid": centroid.tolist(), "jaccard": overlaps,
                     "best_offline": best + 1, "best_jaccard": overlaps[best] if best >= 0
                     else float("nan"),
                     "offline_share": float(offline_sets[best].mean()) if best >= 0
                     else float("nan")})
    return rows


class Pinball:
    """The medium Pinball map: its options' env name, probe walks and set drawing."""

    def __init__(self):
        from covering.envs.pinball.config import load_config

        self.config = load_config("pinball_medium_gp1")
        self.env = self.config.name

    def probe(self, seed: int) -> np.ndarray:
        from covering.discovery import sample_pinball

        return sample_pinball(self.config, (), 100, 1000, np.random.default_rng([seed, 99]))[0].obs

    def draw(self, option, ax) -> None:
        from covering.plots import plot_termination_set

        plot_termination_set(option.termination, ax=ax)


class PointMaze:
    """PointMaze: its options' env name, probe walks (uniform random actions) and set drawing."""

    def __init__(self):
        from covering.envs.point.layouts import LAYOUTS
        from covering.point_discovery import point_env_name

        self.layout, self.env = LAYOUTS["maze"], point_env_name("maze")

    def probe(self, seed: int) -> np.ndarray:
        from covering.point_discovery import sample_point

        return sample_point("maze", 100, 1000, np.random.default_rng([seed, 99])).obs

    def area(self, option) -> dict:
        """The set over the maze's free space at zero heading: its share of the free area,
        its centroid and its median path distance from the start along the corridor."""
        from covering.experiments.point_figures import termination_grid
        from covering.point_discovery import corridor_distance

        xs, ys, mask = termination_grid(option, self.layout)
        xx, yy = np.meshgrid(xs, ys)
        points = np.stack([xx.ravel(), yy.ravel()], axis=1)
        free = self.layout.clearance(points) > 0
        inside = points[free & mask.ravel()]
        if not len(inside):
            return {"area_share": 0.0, "area_centroid": [float("nan")] * 2,
                    "corridor_median": float("nan")}
        return {"area_share": float(mask.ravel()[free].mean()),
                "area_centroid": inside.mean(axis=0).tolist(),
                "corridor_median": float(np.median(corridor_distance(self.layout, inside)))}

    def draw(self, option, ax) -> None:
        from covering.experiments.point_figures import draw_layout, termination_grid

        draw_layout(self.layout, ax)
        xs, ys, mask = termination_grid(option, self.layout)
        ax.contourf(xs, ys, mask.astype(float), levels=[0.5, 1.5], colors=["tab:red"],
                    alpha=0.35, zorder=2)


DOMAINS = {"pinball": Pinball, "maze": PointMaze}


def plot_sets(online: tuple, offline: tuple, path: str, seed: int, domain) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from covering.plots import save_figure

    columns = max(len(online), len(offline))
    rows = [("online", online), ("offline", offline)] if offline else [("online", online)]
    fig, axes = plt.subplots(len(rows), columns, figsize=(3 * columns, 3 * len(rows)),
                             squeeze=False)
    for row, (name, options) in enumerate(rows):
        for i in range(columns):
            ax = axes[row, i]
            if i < len(options):
                domain.draw(options[i], ax)
                ax.set_title(f"{name} option {i + 1} (seed {seed})", fontsize=9)
            else:
                ax.axis("off")
    save_figure(fig, path)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", choices=sorted(DOMAINS), default="pinball")
    parser.add_argument("--online", required=True, help="online results directory")
    parser.add_argument("--offline", help="offline results directory (without it: the online "
                                          "sets alone)")
    parser.add_argument("--online-agent", default="dco-online-3")
    parser.add_argument("--offline-agent", default="dco-3")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--out", help="write the results here (JSON)")
    parser.add_argument("--plot", help="draw the first seed's sets here (PNG)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from covering.saved_options import load_options

    domain = DOMAINS[args.task]()
    if args.offline is None:
        lines = ["| seed | online option | share of the free area | its centroid (x, y) | "
                 "median path distance from the start | share of probe states |",
                 "|---:|---:|---:|---|---:|---:|"]
    else:
        lines = ["| seed | online option | share of probe states | centroid (x, y) | "
                 "closest offline option | Jaccard | its share |",
                 "|---:|---:|---:|---|---:|---:|---:|"]
    results = {}
    for seed in args.seeds:
        online = load_options(run_dir(Path(args.online), args.online_agent, seed) / "options",
                                 env=domain.env)
        offline = () if args.offline is None else load_options(
            run_dir(Path(args.offline), args.offline_agent, seed) / "options", env=domain.env)
        rows = compare_sets(online, offline, domain.probe(seed))
        if hasattr(domain, "area"):
            rows = [{**r, **domain.area(o)} for r, o in zip(rows, online, strict=True)]
        results[str(seed)] = rows
        for r in rows:
            if args.offline is None:
                cx, cy = r.get("area_centroid", r["centroid"])
                area, far = r.get("area_share", np.nan), r.get("corridor_median", np.nan)
                lines.append(f"| {seed} | {r['option']} | {area:.3f} | ({cx:.2f}, {cy:.2f}) | "
                             f"{far:.1f} | {r['share']:.3f} |")
            else:
                lines.append(f"| {seed} | {r['option']} | {r['share']:.3f} | "
                             f"({r['centroid'][0]:.2f}, {r['centroid'][1]:.2f}) | "
                             f"{r['best_offline']} | {r['best_jaccard']:.2f} | "
                             f"{r['offline_share']:.3f} |")
        if args.plot and seed == args.seeds[0]:
            plot_sets(online, offline, args.plot, seed, domain)
    meta = {"task": args.task, "online": args.online, "offline": args.offline,
            "online_agent": args.online_agent,
            "offline_agent": args.offline_agent, "probe": "100 walks x 1000 steps, rng (seed, 99)"}
    report(args.out, args.json, results, meta, "\n".join(lines))


if __name__ == "__main__":
    main()
