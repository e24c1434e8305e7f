"""`agglodem build --particles N --surface-energy G [G ...] --seed S --output PATH [--config build.toml]`
(docs/preparation.md); beside each agglomerate file it writes X.build.toml, the settings that prepare it again."""

import sys
import time
from pathlib import Path

import click

from ..errors import AgglodemError, InputError
from ..settings.build import MIX_SETTINGS, N_PARTICLES, SEED, SIZE_SETTINGS, SURFACE_ENERGIES, mixture_of
from ..settings.config_file import build_record_path
from ._common import warnings_as_lines
from ._settings import given, setting_options


def family_file_name(surface_energy):
    """File name of one member of a family in its folder, e.g. gamma_1e-07.h5, gamma_0.02.h5."""
    return f"gamma_{surface_energy:g}.h5"


def _targets(output, gammas, overwrite):
    """Output file per gamma; checks (and for a family creates) the place before any work."""
    from ..io.atomic import check_writable_parent

    output = Path(output)
    if len(gammas) == 1 and not output.is_dir():
        paths = [check_writable_parent(output)]
    else:
        if output.exists() and not output.is_dir():
            raise InputError(f"{output} is a file; several surface energies need a folder for one file each")
        if not output.exists():
            check_writable_parent(output)
            output.mkdir()
        paths = [check_writable_parent(output / family_file_name(g)) for g in gammas]
    existing = [str(p) for p in paths if p.exists()]
    if existing and not overwrite:
        raise InputError(f"{', '.join(existing)} exists; pass --overwrite to replace it")
    return paths


def _line(label, m, wall):
    return (f"{label}: D = {m['diameter_m'] * 1e6:.2f} um, phi = {m['solid_fraction']:.4f}, "
            f"coordination = {m['coordination_number']:.3f}, KE/particle = "
            f"{m['kinetic_energy_per_particle_j']:.3e} J, bonds = {m['bonds']}, wall time = {wall:.1f} s")


@click.command("build")
@setting_options(settings=(N_PARTICLES,))
@click.option("--surface-energy", "-g", "surface_energy", type=float, multiple=True,
              help="gamma [J/m^2] in [0, 10]; more values may follow (--surface-energy 1e-7 1e-5 0.02 1). Required "
                   "(here or as surface_energies_j_m2 in [agglomerate] of --config).")
@click.argument("more_surface_energies", nargs=-1, type=float, metavar="[G ...]")
@setting_options(settings=(SEED,))
@click.option("--output", "-o", type=click.Path(), required=True,
              help="Agglomerate file (one gamma) or folder (one gamma_<G>.h5 per gamma).")
@click.option("--overwrite", is_flag=True, help="Replace existing agglomerate files.")
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None,
              help="TOML file of settings: [material], [model], [agglomerate] and [agglomerate.preparation] as in a "
                   "study file, plus surface_energies_j_m2 in [agglomerate]; flags override it (docs/options.md). "
                   "The X.build.toml written beside an agglomerate file X.h5 prepares it again.")
@setting_options("material", "wall", "model", "preparation")
@setting_options(settings=SIZE_SETTINGS)
@setting_options(settings=MIX_SETTINGS)
@click.option("--threads", type=int, default=None, help="numba threads (default: all cores).")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Progress bars.")
def command(surface_energy, more_surface_energies, output, overwrite, config_file, threads, progress, **kwargs):
    """Prepare agglomerates (docs/preparation.md): one packing, then one gamma-ramped agglomerate per G.

    Material, wall, contact-model and preparation settings are flags too, or keys of a --config
    file (docs/options.md). Beside each agglomerate file X.h5 goes X.build.toml, every setting it
    was prepared with: `agglodem build --config X.build.toml --output NEW.h5` prepares it again,
    bit for bit. An agglomerate that does not hold together (the quiet check broke bonds) is not
    written, and the command then ends with exit status 2.
    """
    with warnings_as_lines():
        _build(surface_energy, more_surface_energies, output, overwrite, config_file, threads, progress, kwargs)


def _not_holding(agglomerate, diameter):
    """Why an agglomerate does not hold together, and what to change, for the error line."""
    quiet = next((s for s in reversed(agglomerate.log) if s.get("stage") == "quiet"), {})
    unsettled = [s["stage"] for s in agglomerate.log if s.get("converged") is False]
    why = (f"the quiet check broke {quiet.get('bond_breaks', '?')} bonds and left {quiet.get('fragments', '?')} "
           "fragments" + (f"; the {' and '.join(unsettled)} did not converge" if unsettled else ""))
    advice = "prepare it longer (--packing-max-time, --relax-max-time) or with a larger surface energy"
    from ..settings.definitions import setting

    advised = setting("diameter").advised_range
    if diameter not in advised:
        advice = (f"primaries of {diameter * 1e6:g} µm are outside {advised.low * 1e6:g}-{advised.high * 1e6:g} µm, "
                  f"which the preparation's stage times are set for: use smaller primaries, or {advice}")
    return f"gamma = {agglomerate.surface_energy:g} J/m^2 does not hold together ({why}): not written; {advice}"


def _values(surface_energy, more_surface_energies, config_file, kwargs):
    """{group: {name: value}} of the build: a --config file's values, each flag given in place;
    the groups "material", "wall", "model" and "preparation" (N, seed, surface energies, diameter
    and the `PreparationSettings` fields)."""
    from ..settings.config_file import merge_given, read_build_config

    flags = {"material": given(kwargs, "material"), "wall": given(kwargs, "wall"), "model": given(kwargs, "model"),
             "preparation": given(kwargs, "preparation", settings=(N_PARTICLES, SEED, *SIZE_SETTINGS,
                                                                  *MIX_SETTINGS))}
    gammas = [*surface_energy, *more_surface_energies]
    if gammas:
        flags["preparation"][SURFACE_ENERGIES.name] = gammas  # checked by check_surface_energies
    values = merge_given(read_build_config(config_file), flags) if config_file else flags
    if SURFACE_ENERGIES.name not in values["preparation"]:
        raise InputError("the surface energies are missing: give --surface-energy G [G ...] [J/m^2] "
                         "(or surface_energies_j_m2 in [agglomerate] of --config)")
    return values


def _write_record(agglomerate, path):
    """X.build.toml beside X.h5: the settings that prepare the agglomerate again, bit for bit."""
    from .. import __version__
    from ..io.atomic import atomic_write_text
    from ..settings.config_file import build_config_text

    record = build_record_path(path)
    atomic_write_text(record, build_config_text(
        agglomerate, header=f"agglodem {__version__}: the settings of {Path(path).name}; agglodem build --config "
                            f"{record.name} --output NEW.h5 prepares it again, bit for bit"))


def _build(surface_energy, more_surface_energies, output, overwrite, config_file, threads, progress, kwargs):
    from ..settings.definitions import setting
    from ..settings.resolve import contact_model, material
    from ..setups.agglomerate import PreparationSettings, check_surface_energies, iter_family

    start = time.perf_counter()
    written, failed = [], []
    try:
        values = _values(surface_energy, more_surface_energies, config_file, kwargs)
        materials, models = {**values["material"], **values["wall"]}, values["model"]
        preparation = values["preparation"]
        gammas = preparation.pop(SURFACE_ENERGIES.name)
        n_particles = preparation.pop(N_PARTICLES.name, N_PARTICLES.default)
        seed = preparation.pop(SEED.name, SEED.default)
        diameter = preparation.pop("diameter", setting("diameter").default)
        sizes = {s.name: preparation.pop(s.name) for s in SIZE_SETTINGS if s.name in preparation}
        first = material(materials)
        mixture = mixture_of(preparation, first)  # docs/mixtures.md; None: one material
        settings = PreparationSettings(**preparation)
        _, gammas = check_surface_energies(gammas)
        from ..simulation import say_if_compiling
        say_if_compiling()  # the first Simulation compiles the engine
        family = iter_family(gammas, n_particles=n_particles, diameter=diameter, seed=seed, settings=settings, **sizes,
                             material=first, mixture=mixture, model=contact_model(models) if models else None,
                             progress=progress, threads=threads)  # checks its input; builds when iterated
        paths = _targets(output, gammas, overwrite)
        for k, (agglomerate, path) in enumerate(zip(family, paths)):
            if k == 0:
                packing = next(s for s in agglomerate.log if s["stage"] == "packing")
                click.echo(_line(f"packing (gamma = {settings.packing_surface_energy:g} J/m^2, after the pull)",
                                 agglomerate.packing, packing["wall_time_s"]))
            wall = sum(s["wall_time_s"] for s in agglomerate.log if s["stage"] in ("ramp", "relaxation", "quiet"))
            line = _line(f"gamma = {agglomerate.surface_energy:g} J/m^2", agglomerate.measures(), wall)
            if agglomerate.mixture is not None:  # docs/mixtures.md
                line += (f", species 1 ({agglomerate.mixture.arrangement}): {int(agglomerate.species.sum())} of "
                         f"{agglomerate.n_particles}")
            if agglomerate.surface_energy > 0 and not agglomerate.holds_together:
                failed.append(_not_holding(agglomerate, diameter))
                replaced = Path(path).exists()  # --overwrite was given: the earlier file is not this one
                Path(path).unlink(missing_ok=True)
                build_record_path(path).unlink(missing_ok=True)
                click.echo(f"{line}, DOES NOT hold together: not written"
                           + (f" (the earlier {path} was removed)" if replaced else ""))
                continue
            agglomerate.save(path)
            _write_record(agglomerate, path)
            written.append(path)
            held = "holds together" if agglomerate.holds_together else "no adhesion: a loose packing"
            click.echo(f"{line}, {held} -> {path}")
    except AgglodemError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo(f"interrupted: {len(written)} agglomerate file(s) written; unfinished ones were not", err=True)
        sys.exit(130)
    click.echo(f"total wall time {time.perf_counter() - start:.1f} s")
    for message in failed:
        click.echo(f"error: {message}", err=True)
    if failed:
        sys.exit(2)
