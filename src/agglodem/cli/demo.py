"""`agglodem demo`: the README's main job on a small default case."""

import json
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
@click.option("--overwrite", is_flag=True, help="Replace an earlier demo in the folder.")
@report_errors
def command(particles, output, seed, threads, overwrite):
    """Build a small agglomerate family, run two impacts in different regimes, draw the figures."""
    from ..setups.agglomerate import build_agglomerate
    from ..setups.impact import impact

    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    gammas = sorted({g for g, _ in DEMO_CASES})
    click.echo(f"building {particles} primaries, one packing, gamma = {', '.join(f'{g:g}' for g in gammas)} J/m^2")
    start = time.monotonic()
    family = build_agglomerate(particles, surface_energy=gammas, seed=seed, progress=True, threads=threads)
    by_gamma = {}
    for agg in family:
        path = out / f"agglomerate_g{agg.surface_energy:g}.h5"
        agg.save(path)
        by_gamma[agg.surface_energy] = agg
        m = agg.measures()
        click.echo(f"  gamma {agg.surface_energy:g}: D = {m['diameter_m'] * 1e6:.1f} um, "
                   f"phi = {m['solid_fraction']:.3f}, coordination {m['coordination_number']:.2f} -> {path}")
    click.echo(f"built in {time.monotonic() - start:.0f} s")
    summaries = []
    for gamma, velocity in DEMO_CASES:
        run_dir = out / f"impact_g{gamma:g}_v{velocity:g}"
        click.echo(f"impact: gamma = {gamma:g} J/m^2, V = {velocity:g} m/s -> {run_dir}")
        result = impact(by_gamma[gamma], velocity, output=run_dir, overwrite=overwrite, progress=True,
                        threads=threads)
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
