"""The `covering` command: `eigen`, `coverage`, `cover-time`, `sweep`, `report`, `experiment`,
`discover`, `diayn`, `atari`, `archive`, `paper-figures`
(see `covering <command> --help`).

Bad input ends with one line on stderr, `covering: error: ...`, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys

from covering.cliargs import add_config_args, build
from covering.config import (
    DIAYNConfig,
    DiscoveryConfig,
    DQNConfig,
    EigenConfig,
    GridSampleConfig,
    OptionConfig,
    PinballDiscoveryConfig,
    QConfig,
    SACConfig,
)


def _common(parser: argparse.ArgumentParser, *, env_default: str) -> None:
    parser.add_argument("--env", default=env_default,
                        help=f"environment, grid:MAP with MAP a bundled name or a path "
                             f"(default: {env_default})")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="show progress bars on stderr (default: when stderr is a terminal)")


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="covering", description=(
        "Deep covering options (Jinnai et al., ICLR 2020): learn Laplacian eigenfunctions and "
        "build exploration options from them."))
    sub = parser.add_subparsers(dest="command", required=True)

    eigen = sub.add_parser("eigen", help="learn f on a grid and compare it with the exact "
                                         "Fiedler vector")
    _common(eigen, env_default="grid:GridRoom-16")
    eigen.add_argument("--obs", default="xy", choices=("xy", "onehot", "image"),
                       help="observation kind f is learned on (default: xy)")
    eigen.add_argument("--output", metavar="DIR",
                       help="write eigenfunction.csv (row,col,f), config.json and the weights")
    add_config_args(eigen, GridSampleConfig, title="sampling")
    add_config_args(eigen, EigenConfig, title="eigenfunction")

    coverage = sub.add_parser("coverage", help="the paper's Figure 4 protocol on a grid: "
                                               "cells visited without and with options")
    _common(coverage, env_default="grid:fourroom")
    coverage.add_argument("--options", type=int, default=1, help="options to discover")
    coverage.add_argument("--steps", type=int, default=100, help="steps per walk")
    coverage.add_argument("--walks", type=int, default=10, help="walks per measurement")
    coverage.add_argument("--seeds", type=int, default=5,
                          help="number of seeds, from --seed on (default: 5)")
    add_config_args(coverage, DiscoveryConfig, title="discovery")
    add_config_args(coverage, EigenConfig, title="eigenfunction")
    add_config_args(coverage, OptionConfig, title="option")

    cover = sub.add_parser("cover-time", help="cover time of a random walk with the options "
                                              "found by a method")
    _common(cover, env_default="grid:fourroom")
    cover.add_argument("--method", default="none", choices=("none", "covering", "dco"),
                       help="none, exact tabular covering options, or deep covering options")
    cover.add_argument("--options", type=int, default=0, help="number of options")
    cover.add_argument("--walks", type=int, default=1000, help="Monte Carlo walks (default: 1000)")
    cover.add_argument("--max-steps", type=int, default=60_000,
                       help="step cap per walk; walks that hit it are reported as censored")
    add_config_args(cover, DiscoveryConfig, title="discovery", defaults={"start": "uniform"})
    add_config_args(cover, EigenConfig, title="eigenfunction")
    add_config_args(cover, OptionConfig, title="option")

    sweep = sub.add_parser("sweep", help="run a sweep spec (runs over axes and seeds) into a "
                                         "crash-safe results directory")
    sweep.add_argument("spec", help="a .toml or .py sweep spec, or a bundled spec name "
                                    "(eigen-benchmark, eigen-benchmark-quick, ...)")
    sweep.add_argument("--out", required=True, metavar="DIR",
                       help="results directory, one subdirectory per run")
    sweep.add_argument("--backend", default="local", choices=("local", "ray", "serial"),
                       help="local processes (default), Ray tasks, or in-process (debugging)")
    sweep.add_argument("--workers", type=int, default=None,
                       help="worker processes, or CPUs of a local Ray instance "
                            "(default: the CPU count)")
    sweep.add_argument("--resume", action="store_true",
                       help="skip finished runs in DIR and rerun unfinished ones from the start")
    sweep.add_argument("--reuse", action="append", default=[], metavar="DIR",
                       help="another results folder: a run finished there under the same id "
                            "(same task, config, seed and labels) is copied in, not run "
                            "(repeatable)")
    sweep.add_argument("--seeds", type=int, nargs="+", default=None, metavar="SEED",
                       help="run only these of the spec's seeds, with the same run ids (the "
                            "rest can follow later into the same DIR with --resume, with "
                            "--seeds of their own or without)")
    sweep.add_argument("--address", default=None,
                       help="Ray cluster address (--backend ray); without it, a local instance")
    sweep.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True,
                       help="a bar over runs and a line per finished run (default: on)")
    sweep.add_argument("--cache", default=None, metavar="DIR",
                       help="discovery cache shared by runs and sweeps (default: "
                            "discovery-cache beside DIR)")
    sweep.add_argument("--no-cache", action="store_true",
                       help="compute every discovery afresh and store none")

    experiment = sub.add_parser("experiment", help="run the sweeps behind a result of the "
                                                   "paper, with reports and figures",
                                description="Run the sweeps behind a result of the paper and "
                                            "write its report. It always resumes: run the same "
                                            "command again with the same --out, and the runs "
                                            "finished there are kept and the rest are run.")
    experiment.add_argument("name", choices=("pinball-offline", "point-offline", "online",
                                             "atari"),
                            help="pinball-offline: Figure 3e, Table 1 and Figure 4a-d; "
                                 "point-offline: Figures 3f-h and 4e-g; online: Figures 3i-l; "
                                 "atari: Figure 4h-j")
    experiment.add_argument("--full", action="store_true",
                            help="the paper's budget (default: a reduced one, minutes on 2 cores)")
    experiment.add_argument("--out", default="runs", metavar="DIR",
                            help="where the sweeps and the summary go (default: runs)")
    experiment.add_argument("--backend", default="local", choices=("local", "ray", "serial"))
    experiment.add_argument("--workers", type=int, default=None)
    experiment.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True)

    discover = sub.add_parser(
        "discover", help="discover options offline and save them (f and policy weights, JSON "
                         "metadata): in Pinball, or in any registered Gymnasium environment "
                         "with a Box observation",
        description="With --env a Pinball configuration, Pinball's own discovery (its "
                    "options below). With --env a registered Gymnasium id, the generic one "
                    "(covering.gym_discovery): --episodes and --steps of random play per "
                    "option, --k, --orient, --option-reward and --max-option-steps as below "
                    "with the defaults of covering.config.gym (k 10, cap 200), f as below "
                    "(default: two layers of 64, 2000 steps), and the option policies by "
                    "double DQN (--policy-... options) or, for continuous actions, DDPG.")
    discover.add_argument("--env", default="pinball_medium_gp1",
                          help="a Pinball configuration (a bundled name or a .cfg path) or a "
                               "registered Gymnasium id, e.g. MountainCar-v0 (default: "
                               "pinball_medium_gp1)")
    discover.add_argument("--options", type=int, default=3, help="options to discover")
    discover.add_argument("--out", required=True, metavar="DIR", help="where the options go")
    discover.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    discover.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    discover.add_argument("--json", action="store_true",
                          help="end with one JSON line of diagnostics: reach_rate and "
                               "reach_steps_median per option (20 tries from the start, 5%% "
                               "random actions in Pinball), in Pinball also near_goal_with/"
                               "without and coverage_with/without (10 walks each), seconds")
    discover.add_argument("--episodes", type=int, default=None,
                          help="a Gymnasium id: episodes of random play per option (default: "
                               "20)")
    discover.add_argument("--steps", type=int, default=None,
                          help="a Gymnasium id: cap on an episode's steps (default: 1000; the "
                               "environment's own time limit may end it sooner)")
    add_config_args(discover, PinballDiscoveryConfig, title="discovery", unset=True)
    add_config_args(discover, EigenConfig, title="eigenfunction", unset=True,
                    defaults={"eta": 1.0})
    add_config_args(discover, QConfig, title="Fourier Q-learning (Pinball)")
    add_config_args(discover, DQNConfig, title="the option policies' double DQN (a Gymnasium "
                                               "id; options --policy-...)", unset=True,
                    prefix="policy-")

    diayn = sub.add_parser("diayn", help="pretrain DIAYN's skills without reward and save "
                                         "them (safetensors weights, JSON metadata)")
    diayn.add_argument("--env", default="covering/PinballEmpty-v0",
                       help="a registered Gymnasium id with a bounded Box observation "
                            "(default: covering/PinballEmpty-v0); a point task "
                            "(covering/Point*-v0) starts from the paper's point settings, "
                            "3 x 256 networks at Adam 0.005 and a 2 x 256 discriminator at "
                            "0.001, and the options below override them")
    diayn.add_argument("--out", metavar="DIR", help="where the skills go (default: not saved)")
    diayn.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    diayn.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    diayn.add_argument("--json", action="store_true",
                       help="end with one JSON line: discriminator_accuracy (held out, over "
                            "fresh episodes of each skill), skill_accuracy, updates, seconds")
    add_config_args(diayn, DIAYNConfig, title="DIAYN", unset=True)
    add_config_args(diayn, SACConfig, title="SAC, the skill learner", unset=True)

    from covering.config.atari import ATARI_GAMES, AtariDiscoveryConfig

    atari = sub.add_parser("atari", help="discover options from pixels in an Atari game and "
                                         "plot where they terminate (Figure 4h-j)")
    atari.add_argument("--game", required=True, choices=ATARI_GAMES)
    atari.add_argument("--options", type=int, default=3, help="options to discover (default: 3)")
    atari.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    atari.add_argument("--out", required=True, metavar="DIR",
                       help="where the summary, the figure and its data go")
    atari.add_argument("--json", action="store_true",
                       help="end with one JSON line: below_median_share and terminated_share "
                            "per option, separation_ratio, seconds")
    add_config_args(atari, AtariDiscoveryConfig, title="discovery")
    add_config_args(atari, EigenConfig, title="f (options --f-...)", unset=True, prefix="f-")
    add_config_args(atari, DQNConfig, title="the option policy (options --policy-...)",
                    unset=True, prefix="policy-")

    paper = sub.add_parser("paper-figures", help="the paper's Figures 1 and 2 on a grid map: "
                                                 "distance by the Fiedler vector against "
                                                 "Euclidean, and a deep covering option's "
                                                 "sets against a point option's")
    paper.add_argument("--env", default="grid:fourroom",
                       help="grid:MAP, a bundled name or a path (default: grid:fourroom)")
    paper.add_argument("--out", required=True, metavar="DIR", help="where the two PNGs go")
    paper.add_argument("--k", type=float, default=10.0,
                       help="percentile of the deep covering option's termination set "
                            "(default: 10)")
    paper.add_argument("--seed", type=int, default=0, help="random seed of f (default: 0)")

    archive = sub.add_parser("archive", help="copy a results folder's finished runs, text "
                                             "files only (no weights), into another folder")
    archive.add_argument("dir", metavar="DIR", help="the --out directory of a sweep")
    archive.add_argument("dest", metavar="DEST", help="where the copy goes (a results folder "
                                                     "that report reads and --resume extends)")

    report = sub.add_parser("report", help="tables over seeds, Welch t-tests and learning "
                                           "curves from a results directory")
    report.add_argument("dir", metavar="DIR", help="the --out directory of a sweep")
    report.add_argument("--compare", default=None, metavar="AXIS:BASELINE",
                        help="Welch t-test of each value of AXIS against BASELINE, and one "
                             "line per value in the plots (default: the spec's report.compare)")
    report.add_argument("--out", default=None, metavar="FILE",
                        help="where the Markdown goes (default: DIR/report.md)")
    report.add_argument("--plots", default=None, metavar="FOLDER",
                        help="where the PNGs go (default: DIR/plots)")
    report.add_argument("--smooth", type=int, default=None,
                        help="moving average over this many points in the plots")
    report.add_argument("--timing", action=argparse.BooleanOptionalAction, default=True,
                        help="include machine-dependent timings (default: on)")
    return parser


def run_experiment_command(args: argparse.Namespace) -> int:
    """`sweep`, `report`, `experiment` and `discover`: they print as they go instead of
    returning one result."""
    from covering.discover_commands import run_atari, run_diayn, run_discover
    from covering.experiments import load_sweep, run_sweep, write_report
    from covering.experiments.experiment import run_experiment

    if args.command == "discover":
        return run_discover(args)
    if args.command == "diayn":
        return run_diayn(args)
    if args.command == "atari":
        return run_atari(args)
    if args.command == "paper-figures":
        from pathlib import Path

        from covering.commands import parse_env
        from covering.paper_figures import figure1, figure2

        grid, out = parse_env(args.env), Path(args.out)
        for path in (figure1(grid, out / "figure1_fiedler_distance.png"),
                     figure2(grid, out / "figure2_option_sets.png", k=args.k, seed=args.seed)):
            print(f"written {path}")
        return 0
    if args.command == "archive":
        from covering.experiments.store import archive_runs

        print(f"{archive_runs(args.dir, args.dest)} finished runs copied to {args.dest}")
        return 0
    if args.command == "experiment":
        text, path = run_experiment(args.name, full=args.full, out=args.out,
                                    backend=args.backend, workers=args.workers,
                                    progress=args.progress)
        print(text, end="")
        print(f"\nreport written to {path}")
        return 0

    if args.command == "report":
        text, _ = write_report(args.dir, compare=args.compare, out=args.out,
                               plots_dir=args.plots, include_timing=args.timing,
                               smooth=args.smooth)
        print(text, end="")
        return 0
    sweep = load_sweep(args.spec)
    outcome = run_sweep(sweep, args.out, backend=args.backend, seeds=args.seeds,
                        workers=args.workers, resume=args.resume, address=args.address,
                        progress=args.progress,
                        cache=False if args.no_cache else (args.cache or True),
                        reuse=tuple(args.reuse))
    if outcome.reused:
        print(f"{len(outcome.reused)} finished runs copied from {', '.join(args.reuse)}")
    print(f"{outcome.total} runs in {outcome.out}: {outcome.skipped} already done, "
          f"{len(outcome.finished)} finished now, {len(outcome.failed)} failed")
    for run_id, error in outcome.failed.items():
        print(f"  failed {run_id}: {error} (see {outcome.out / run_id / 'traceback.txt'})")
    if outcome.failed:
        return 1
    print(f"report: covering report {outcome.out}")
    return 0


def _print(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
        return
    width = max(len(k) for k in result)
    for key, value in result.items():
        if isinstance(value, float):
            value = f"{value:.6g}"
        elif isinstance(value, list) and value and isinstance(value[0], float):
            value = "[" + ", ".join(f"{v:.4g}" for v in value) + "]"
        print(f"{key:<{width}}  {value}")


def run(args: argparse.Namespace) -> dict:
    from covering import commands

    grid = commands.parse_env(args.env)
    if args.progress is None:
        args.progress = sys.stderr.isatty()
    if args.command == "eigen":
        return commands.run_eigen(grid, eigen=build(EigenConfig, args),
                                  sample=build(GridSampleConfig, args), obs=args.obs,
                                  seed=args.seed, output=args.output, progress=args.progress)
    if args.command == "coverage":
        return commands.run_coverage(grid, n_options=args.options, steps=args.steps,
                                     seeds=args.seeds, seed=args.seed, walks=args.walks,
                                     eigen=build(EigenConfig, args),
                                     option=build(OptionConfig, args),
                                     discovery=build(DiscoveryConfig, args),
                                     progress=args.progress)
    return commands.run_cover_time(grid, method=args.method, n_options=args.options,
                                   walks=args.walks, max_steps=args.max_steps, seed=args.seed,
                                   eigen=build(EigenConfig, args),
                                   option=build(OptionConfig, args),
                                   discovery=build(DiscoveryConfig, args),
                                   progress=args.progress)


def interrupted_hint(args: argparse.Namespace) -> str:
    """What an interrupted command keeps, and how to go on: the sweeps keep finished runs."""
    where = f" in {args.out}" if getattr(args, "out", None) else ""
    if args.command == "sweep":
        return (f"; finished runs are kept{where}, and the same command with --resume runs "
                "the rest")
    if args.command == "experiment":
        return f"; finished runs are kept{where}, and the same command again runs the rest"
    return ""


def main(argv: list[str] | None = None) -> int:
    from covering.eigenfunction import DatasetError
    from covering.io import CheckpointError

    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        if args.command in ("sweep", "report", "experiment", "discover", "diayn", "atari",
                            "archive", "paper-figures"):
            return run_experiment_command(args)
        result = run(args)
    except KeyboardInterrupt:
        print(f"covering: interrupted{interrupted_hint(args)}", file=sys.stderr)
        return 130
    except (ValueError, RuntimeError, DatasetError, CheckpointError, OSError) as err:
        # ConfigError and MapError are ValueErrors: all user-facing, one line each.
        print(f"covering: error: {err}", file=sys.stderr)
        return 2
    _print(result, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
