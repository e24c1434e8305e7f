"""`agglodem demo`: the README's main job on a small default case."""

import json
import sys
import time
from pathlib import Path

import click

from ._common import report_errors

#: (surface energy [J/m^2], impact speed [m/s]) pairs in different regimes at ~500 primaries.
DEMO_CASES = ((1.0, 0.2), (1e-5, 1.0))


@click.command("demo")
@click.option("--particles", type=int, default=500, show_default=True, help="Primaries in the agglomerate.")
@click.option("--output", "-o", type=click.Path(file_okay=False), default="agglodem-demo", show_default=True,
              help="Folder for the agglomerates, runs and figures.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--threads", type=int, default=None, help="numba threads (default: all cores).")
@click.option("--overwrite", is_flag=True, help="Rebuild and rerun everything, replacing an earlier demo in the folder "
              "(without it a rerun reuses what an earlier demo of the same --particles and --seed left there).")
@report_errors
def command(particles, output, seed, threads, overwrite):
    """Build a small agglomerate family, run two impacts in different regimes, draw the figures.

    Run again in the same folder, it reuses the agglomerates and finished runs of an earlier demo
    of the same --particles and --seed (an interrupted impact continues from its checkpoint), and
    replaces those of another; --overwrite replaces everything.
    """
    from ..errors import AgglodemError, InputError
    from ..setups.agglomerate import build_agglomerate, load_agglomerate
    from ..setups.impact import impact

    out = Path(output)
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} is a file; give a folder for the demo")
    out.mkdir(parents=True, exist_ok=True)
    gammas = sorted({g for g, _ in DEMO_CASES})
    paths = {g: out / f"agglomerate_g{g:g}.h5" for g in gammas}
    by_gamma = {}
    if not overwrite and all(p.is_file() for p in paths.values()):
        try:
            by_gamma = {g: load_agglomerate(p) for g, p in paths.items()}
        except AgglodemError:
            by_gamma = {}
        if any((a.n_particles, a.seed, a.surface_energy) != (particles, seed, g) for g, a in by_gamma.items()):
            by_gamma = {}
    reuse = bool(by_gamma)
    if reuse:
        click.echo(f"reusing the agglomerates of an earlier demo in {out} ({particles} primaries, seed {seed}; "
                   "--overwrite rebuilds them)")
    else:
        if any(p.exists() for p in paths.values()):
            click.echo(f"replacing the earlier demo in {out} (other --particles or --seed, or --overwrite)")
        click.echo(f"building {particles} primaries, one packing, gamma = {', '.join(f'{g:g}' for g in gammas)} "
                   "J/m^2")
        start = time.monotonic()
        from ..simulation import say_if_compiling
        say_if_compiling()  # the first Simulation compiles the engine
        family = build_agglomerate(particles, surface_energy=gammas, seed=seed, progress=True, threads=threads)
        for agg in family:
            path = paths[agg.surface_energy]
            agg.save(path)
            by_gamma[agg.surface_energy] = agg
            m = agg.measures()
            click.echo(f"  gamma {agg.surface_energy:g}: D = {m['diameter_m'] * 1e6:.1f} um, "
                       f"phi = {m['solid_fraction']:.3f}, coordination {m['coordination_number']:.2f} -> {path}")
        click.echo(f"built in {time.monotonic() - start:.0f} s")
    summaries = []
    for gamma, velocity in DEMO_CASES:
        run_dir = out / f"impact_g{gamma:g}_v{velocity:g}"
        finished = (run_dir / "summary.json").is_file() and not (run_dir / "checkpoint.h5").exists()
        if reuse and finished:
            click.echo(f"impact: gamma = {gamma:g} J/m^2, V = {velocity:g} m/s: reusing the finished run in {run_dir}")
        elif reuse and (run_dir / "checkpoint.h5").exists():
            click.echo(f"impact: gamma = {gamma:g} J/m^2, V = {velocity:g} m/s -> {run_dir} (continuing from its "
                       "checkpoint)")
        else:
            click.echo(f"impact: gamma = {gamma:g} J/m^2, V = {velocity:g} m/s -> {run_dir}"
                       + (" (replacing the earlier run)" if (run_dir / "config.json").exists() else ""))
        # the same agglomerate: resume (a finished run returns its result); new ones: replace the run
        try:
            result = impact(by_gamma[gamma], velocity, output=run_dir, overwrite=not reuse, resume=reuse,
                            progress=True, threads=threads)
        except KeyboardInterrupt:
            click.echo(f"interrupted: run the same `agglodem demo` again to continue in {out}", err=True)
            sys.exit(130)
        try:
            from ..plotting.run import plot_run
        except ModuleNotFoundError:
            pass
        else:
            plot_run(run_dir)
        s = result.summary
        summaries.append(s)
        click.echo(f"  regime {s['regime']}: {s['n_fragments']} fragment(s), broken-off fraction "
                   f"{s['broken_off_fraction']:.3f}, damage ratio {s['damage_ratio']:.3f}, "
                   f"COR {s['coefficient_of_restitution']}, {s['steps']} steps in {s['wall_time_s']:.0f} s "
                   f"({s['stop_reason']})")
    click.echo(json.dumps(summaries, indent=2))
    click.echo(f"figures: {out}/impact_*/figures/; ParaView: {out}/impact_*/snapshots/particles.pvd")
