"""`agglodem verify`: run the verification cases (docs/model.md#verification) and report (exit 1 if any fails)."""

import json
import math
import sys
import time

import click


def _fmt(x):
    if not math.isfinite(x):
        return str(x)
    return f"{x:.10g}" if x == 0 or 1e-4 <= abs(x) < 1e6 else f"{x:.6e}"


@click.command("verify")
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@click.option("--quick", is_flag=True, help="Coarser sweeps (fewer bisection rounds and samples).")
@click.option("--case", "cases", multiple=True, metavar="ID",
              help="Run only cases whose id contains ID (repeatable); see --list.")
@click.option("--list", "list_cases", is_flag=True, help="List the case ids and exit.")
def command(as_json, quick, cases, list_cases):
    """Check the contact laws and the engine against theory (docs/model.md#verification).

    Prints, per compared number: the case, the expected and measured values, the
    error (relative or absolute, as the case states) against its tolerance, and
    PASS/FAIL. Exits with status 1 if any case fails.
    """
    from ..verification import CASES, run_case

    if list_cases:
        for case in CASES:
            click.echo(f"{case.id:24s} {case.spec}")
        return
    selected = [c for c in CASES if not cases or any(s in c.id for s in cases)]
    if not selected:
        raise click.BadParameter(f"no case id contains any of {list(cases)}", param_hint="--case")
    results, timings = [], {}
    start = time.perf_counter()
    for case in selected:
        if not as_json:
            click.echo(f"running {case.id} ...", err=True)
        rows, seconds = run_case(case, quick=quick)
        results.extend(rows)
        timings[case.id] = seconds
    total = time.perf_counter() - start
    failed = [r for r in results if not r.passed]
    if as_json:
        click.echo(json.dumps({"quick": quick, "passed": not failed, "n_results": len(results),
                               "n_failed": len(failed), "seconds": total, "case_seconds": timings,
                               "results": [r.to_dict() for r in results]}, indent=2))
    else:
        _print_table(results)
        click.echo(f"\n{len(results) - len(failed)}/{len(results)} passed in {total:.1f} s"
                   + (" (quick)" if quick else ""))
        for r in failed:
            click.echo(f"FAILED {r.name}: expected {_fmt(r.expected)}, measured {_fmt(r.measured)}, "
                       f"{r.kind} error {_fmt(r.error)} > {r.tolerance:g}. {r.note}")
    sys.exit(1 if failed else 0)


def _print_table(results):
    name_w = min(max(len(r.name) for r in results), 90)
    header = f"{'case':{name_w}s}  {'expected':>17s}  {'measured':>17s}  {'error':>9s} {'':3s} {'tol':>7s}  result"
    click.echo(header)
    click.echo("-" * len(header))
    for r in results:
        name = r.name if len(r.name) <= name_w else r.name[: name_w - 1] + "~"
        click.echo(f"{name:{name_w}s}  {_fmt(r.expected):>17s}  {_fmt(r.measured):>17s}  {r.error:9.2e} "
                   f"{r.kind:3s} {r.tolerance:7.1e}  {'PASS' if r.passed else 'FAIL'}")
