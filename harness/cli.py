"""Command line: python -m harness run | compare | info."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .errors import HarnessError, ScenarioError
from .fmu import Pool, Unpacked
from .master import RunResult, run
from .results.outputs import compute_metrics, prepare_dir, table, write_json, write_run, write_text
from .scenario import Scenario, load


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:                     # one line, exit status 2
        print(f"harness: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _scenarios(files: list[str], overrides: list[str]) -> list[Scenario]:
    out = []
    for f in files:
        out += load(f, overrides)
    names = [s.name for s in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ScenarioError(f"two runs are named {', '.join(sorted(dup))}: give the variants distinct names")
    return out


def _run_all(scs: list[Scenario], out: Path, engine: str, quiet: bool, plots: bool,
             subdirs: bool) -> list[tuple[RunResult, dict]]:
    """Run every scenario first (nothing is written if one fails), then write all results."""
    pool = Pool()
    try:
        results = []
        for sc in scs:
            r = run(sc, pool, engine=engine, progress=not quiet)
            results.append((r, compute_metrics(r)))
    finally:
        pool.close()
    for r, m in results:
        d = prepare_dir(out / r.name) if subdirs else out
        write_run(d, r, m, plots=plots)
    return results


def cmd_run(a: argparse.Namespace) -> None:
    scs = load(a.scenario, a.set)
    out = prepare_dir(Path(a.out))
    results = _run_all(scs, out, a.engine, a.quiet, not a.no_plots, subdirs=len(scs) > 1)
    md = table([(r.name, m) for r, m in results])
    if len(results) > 1:
        _write_comparison(out, results, md, not a.no_plots)
    print(md, end="")


def _write_comparison(out: Path, results: list[tuple[RunResult, dict]], md: str, plots: bool) -> None:
    write_text(out / "comparison.md", md)
    write_json(out / "comparison.json", {r.name: m for r, m in results})
    if plots:
        from .results.plots import plot_overlay
        plot_overlay(out / "overlay.png", [r for r, _ in results])


def cmd_compare(a: argparse.Namespace) -> None:
    scs = _scenarios(a.scenarios, a.set)
    out = prepare_dir(Path(a.out))
    results = _run_all(scs, out, a.engine, a.quiet, not a.no_plots, subdirs=True)
    md = table([(r.name, m) for r, m in results])
    _write_comparison(out, results, md, not a.no_plots)
    print(md, end="")


def cmd_info(a: argparse.Namespace) -> None:
    u = Unpacked(Path(a.fmu))
    try:
        md = u.md
        print(f"{md.modelName} (FMI {md.fmiVersion}): {md.description or ''}")
        if md.defaultExperiment:
            d = md.defaultExperiment
            print(f"default experiment: start {d.startTime}, stop {d.stopTime}, step {d.stepSize}")
        print(f"{'name':<24} {'causality':<10} {'type':<8} {'unit':<10} {'start':>12}  description")
        for v in md.modelVariables:
            print(f"{v.name:<24} {v.causality:<10} {v.type:<8} {v.unit or '':<10} {str(v.start or ''):>12}  "
                  f"{v.description or ''}")
    finally:
        u.cleanup()


def cmd_ssp(a: argparse.Namespace) -> None:
    from .export.ssp import export
    scs = load(a.scenario, a.set)
    if len(scs) != 1:
        raise ScenarioError(f"{a.scenario}: has {len(scs)} variants; an SSP holds one system")
    print(export(scs[0], Path(a.out), a.name or scs[0].name, a.expose))


def cmd_container(a: argparse.Namespace) -> None:
    from .export.container import build
    scs = load(a.scenario, a.set)
    if len(scs) != 1:
        raise ScenarioError(f"{a.scenario}: has {len(scs)} variants; a container holds one system")
    print(build(scs[0], Path(a.out), a.name or scs[0].name))


def cmd_sweep(a: argparse.Namespace) -> None:
    from .sweep.run import run_sweep
    s = run_sweep(a.scenario, a.out, scheduler=a.scheduler, workers=a.workers, overrides=a.set,
                  stop_after=a.stop_after, quiet=a.quiet, variant=a.variant)
    print(f"{s['runs_done']}/{s['runs_total']} runs: {s['ok']} ok, {s['failed']} failed, {s['diverged']} diverged; "
          f"settled within 2 %: {100 * s['share_settled_2pct']:.1f} %; meeting the claims: "
          f"{100 * s['share_meeting_claims']:.1f} %  ({a.out}/summary.md)")


def cmd_tune(a: argparse.Namespace) -> None:
    import shlex
    from .tune.run import run_tune
    from .tune.spec import from_strings
    spec = from_strings(a.gain, a.box, a.max, a.noise_seeds, a.seed_param, a.objective, a.interior, a.seed,
                        a.maxiter, a.popsize, a.case, a.max_nominal)
    command = "python -m harness " + shlex.join(sys.argv[1:] if a.argv is None else a.argv)
    s = run_tune(a.scenario, a.out, spec, variant=a.variant, name=a.name, overrides=a.set, scheduler=a.scheduler,
                 workers=a.workers, max_evals=a.max_evals, quiet=a.quiet, command=command)
    if s["stopped"]:
        print(f"stopped after {s['new_evaluations']} new candidates ({s['n_evaluations']} in {a.out}); "
              "run the same command again to resume")
    else:
        print(f"best cost {s['cost']:.4g} ({'feasible' if s['feasible'] else 'violates limits'}): "
              + ", ".join(f"{k} = {v:g}" for k, v in s["gains"].items()) + f"  ({a.out}/report.md)")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for bad input or a failed run)."""
    p = _Parser(prog="python -m harness", description="Co-simulate FMI 2.0 Co-Simulation FMUs with fmpy.")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    common = _Parser(add_help=False)
    common.add_argument("--out", required=True, help="output folder")
    common.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE",
                        help="override a parameter (TOML value syntax), repeatable")
    common.add_argument("--engine", choices=("auto", "native", "python"), default="auto",
                        help="stepping loop: native C loop (default when built) or the Python reference loop")
    common.add_argument("--quiet", action="store_true", help="no progress display")
    common.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r = sub.add_parser("run", parents=[common], help="run a scenario (all its variants)")
    r.add_argument("scenario")
    r.set_defaults(fn=cmd_run)
    c = sub.add_parser("compare", parents=[common], help="run several scenarios, write a table and an overlay")
    c.add_argument("scenarios", nargs="+")
    c.set_defaults(fn=cmd_compare)
    i = sub.add_parser("info", help="print the variables of an FMU")
    i.add_argument("fmu")
    i.set_defaults(fn=cmd_info)
    s = sub.add_parser("ssp", help="export a scenario as an SSP 1.0 package")
    s.add_argument("scenario")
    s.add_argument("--out", required=True, help="the .ssp file to write")
    s.add_argument("--name", help="system name (default: the scenario name)")
    s.add_argument("--expose", action="append", default=[], metavar="INSTANCE.OUTPUT",
                   help="an unconnected output to expose as a connector, repeatable")
    s.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE")
    s.set_defaults(fn=cmd_ssp)
    k = sub.add_parser("container", help="build the scenario's closed loop as one FMU (fmpy container)")
    k.add_argument("scenario")
    k.add_argument("--out", required=True, help="the .fmu file to write")
    k.add_argument("--name", help="model name (default: the scenario name)")
    k.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE")
    k.set_defaults(fn=cmd_container)
    w = sub.add_parser("sweep", help="run a [sweep] of a scenario on Dask (local cluster by default)")
    w.add_argument("scenario")
    w.add_argument("--out", required=True, help="output folder (resumes a sweep already there)")
    w.add_argument("--variant", help="the variant to sweep, for a scenario with [[variants]]")
    w.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    w.add_argument("--workers", type=int, help="workers of the local cluster (default: one per core)")
    w.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE")
    w.add_argument("--stop-after", type=int, metavar="N", help="run at most N more runs, then stop")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(fn=cmd_sweep)
    t = sub.add_parser("tune", help="tune controller gains against the worst case over an uncertainty box")
    t.add_argument("scenario")
    t.add_argument("--out", required=True, help="output folder (resumes a tuning already there)")
    t.add_argument("--variant", help="the scenario variant to start from (needed if it has variants)")
    t.add_argument("--name", help="name of the tuned variant written to best_variant.toml")
    t.add_argument("--gain", action="append", default=[], metavar="INSTANCE.PARAM=LOW:HIGH[:log]")
    t.add_argument("--box", action="append", default=[], metavar="INSTANCE.PARAM=LOW:HIGH",
                   help="uncertainty axis as factors of the nominal value (corners + interior points)")
    t.add_argument("--interior", type=int, default=4, help="random interior points of the box (default 4)")
    t.add_argument("--noise-seeds", default="1,2", help="sensor-noise seeds per box point (default 1,2)")
    t.add_argument("--seed-param", default="plant.noise_seed", help="parameter the noise seeds set")
    t.add_argument("--objective", default="settling_time", help="metric whose worst case is minimised")
    t.add_argument("--case", choices=("worst", "nominal"), default="worst",
                   help="minimise the objective's worst case over the box, or its value at the nominal point")
    t.add_argument("--max", action="append", default=[], metavar="METRIC=LIMIT", help="worst-case constraint")
    t.add_argument("--max-nominal", action="append", default=[], metavar="METRIC=LIMIT",
                   help="constraint at the nominal point (worst over the noise seeds)")
    t.add_argument("--seed", type=int, default=1, help="seed of the optimizer and the interior points")
    t.add_argument("--maxiter", type=int, default=10, help="differential-evolution generations")
    t.add_argument("--popsize", type=int, default=5, help="population size per searched gain")
    t.add_argument("--max-evals", type=int, help="score at most N new candidates, then stop (resumable)")
    t.add_argument("--scheduler", help="address of an existing Dask scheduler")
    t.add_argument("--workers", type=int, default=1, help="workers of the local cluster (default 1)")
    t.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE")
    t.add_argument("--quiet", action="store_true", help="no progress lines")
    t.set_defaults(fn=cmd_tune, argv=argv)
    a = p.parse_args(argv)
    try:
        a.fn(a)
    except HarnessError as e:
        print(f"harness: error: {e}", file=sys.stderr)
        return 2
    return 0
