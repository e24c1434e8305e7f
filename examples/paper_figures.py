"""The paper's figures at the paper's points and times (docs/figures/paper/README.md).

    python examples/paper_figures.py STUDY_DIR [--output runs/paper-figures]
        [--figures docs/figures/paper] [--only fig3 fig4 ...] [--threads 1]

STUDY_DIR: a folder of `agglodem study --preset default` (the steady-state map). Its agglomerates
and its points' settings (orientation 0 of each grid point) are used, so every run here is the
impact of that study point: the same agglomerate, orientation, gap and time step. Figures 6, 8,
9 and 12 are drawn from the study's point folders; Figures 3, 4, 10 and 11 need snapshots at
the paper's own times, so they are run again here (in --output, resumable) with those snapshot
times and a fixed end at the last of them (early stop off). A study point restored from an
archive (examples/study_archive.py: no time series, no snapshots) is run again here with the
study's own settings, which gives the same run. An agglomerate the study has not
prepared yet is prepared into its folder the way the study would (and then used by it); a
figure drawn from a study point that has not finished is skipped with a line saying so. Figures 5, 7 and 13 are the study's own
(`agglodem report`, docs/regime-map/).
"""

import argparse
import math
from pathlib import Path

US = 1e-6

#: Run again here: name -> (gamma [J/m^2], V [m/s], snapshot times after contact [s]).
RERUNS = {
    "fig3": (1.0, 0.2, (0.0, 0.26 * US, 0.53 * US, 0.79 * US, 422 * US, 2345 * US)),
    "fig4": (1.0, 5.0, (0.0, 0.21 * US, 0.53 * US, 16 * US, 28 * US, 115 * US)),
    **{f"fig10_v{v:g}": (0.02, v, (0.0, 63 * US)) for v in (1.0, 3.0, 5.0)},
    **{f"fig11_g{g:g}": (g, 1.0, (0.0, 47 * US)) for g in (0.02, 0.01, 0.001, 0.0001, 1e-05)},
}
#: Drawn from the study's point folders: name -> (gamma, V).
FROM_STUDY = {"fig6": (0.02, 0.02), "fig8": (0.02, 1.0), "fig9": (0.02, 1.0), "fig12": (4e-05, 0.2)}
#: Times of the rows of Fig. 9 [s] (the paper gives none): across the study's snapshots.
FIG9_TIMES = (0.0, 1 * US, 5 * US, 20 * US, 50 * US, 200 * US)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study_dir")
    parser.add_argument("--output", default="runs/paper-figures")
    parser.add_argument("--figures", default=str(Path(__file__).resolve().parents[1] / "docs" / "figures" / "paper"))
    parser.add_argument("--only", nargs="*", default=None, help="figure names, e.g. fig3 fig10")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()

    from agglodem.plotting.paper import (force_network_panels_figure, fragment_velocity_figure,
                                         fragments_and_time_series, save_figure, vertical_velocity_figure)
    from agglodem.setups.impact import impact
    from agglodem.sweeps import load_study
    from agglodem.sweeps.study_execution import prepare_agglomerate
    from agglodem.sweeps.study_folder import agglomerate_path, point_dir

    study_dir = Path(args.study_dir)
    study = load_study(study_dir / "study.toml")
    points = {(p.surface_energy, p.velocity): p for p in study.points() if p.rotation == 0}
    figures = Path(args.figures)
    figures.mkdir(parents=True, exist_ok=True)
    wanted = lambda name: args.only is None or name in args.only or name.split("_")[0] in args.only  # noqa: E731

    def study_point(gamma, velocity):
        p = points.get((gamma, velocity))
        if p is None:
            raise SystemExit(f"the study has no grid point gamma = {gamma:g}, V = {velocity:g}")
        return p

    def study_agglomerate(name, gamma):
        """The study's agglomerate of gamma, prepared the way the study would where it is missing."""
        path = agglomerate_path(study, study_dir, gamma)
        if not path.exists():
            print(f"{name}: preparing gamma = {gamma:g} as the study would ({path})")
            prepare_agglomerate(study, study_dir, gamma)
        return path

    ran = {}
    for name, (gamma, velocity, times) in RERUNS.items():
        if not wanted(name):
            continue
        p = study_point(gamma, velocity)
        agglomerate = study_agglomerate(name, gamma)
        settings = study.impact_settings(p)
        settings.update(snapshot_times=times, early_stop=False, end_time=None,
                        max_time=max(times) + 0.5 * US, threads=args.threads)
        out = Path(args.output) / name
        print(f"{name}: gamma = {gamma:g}, V = {velocity:g}, to {max(times) / US:g} us after contact -> {out}")
        result = impact(agglomerate, velocity, output=out, resume=True, progress=True, **settings)
        print(f"  {result.summary['regime']}, {result.summary['n_fragments']} fragments, "
              f"wall time {result.summary.get('wall_time_s', math.nan):.0f} s")
        ran[name] = out

    def save(fig, name):
        save_figure(fig, figures / f"{name}.png")
        print(f"wrote {figures / (name + '.png')}")

    for name in ("fig3", "fig4"):  # the net force shows the impact's wave, the load the squeeze it leaves
        if name in ran:
            save(force_network_panels_figure(ran[name], RERUNS[name][2], ("net", "load"), times_across=True),
                 f"{name}_force_network")
    fig10 = [(ran[k], f"V = {RERUNS[k][1]:g} m/s") for k in ran if k.startswith("fig10")]
    if fig10:
        save(fragment_velocity_figure(fig10, 63 * US, legend_title="γ = 0.02 J/m²"), "fig10_fragment_speed")
    fig11 = [(ran[k], f"γ = {RERUNS[k][0]:g} J/m²") for k in ran if k.startswith("fig11")]
    if fig11:
        save(fragment_velocity_figure(fig11, 47 * US, vertical=True, legend_title="V = 1 m/s"),
             "fig11_fragment_vertical_velocity")

    for name, (gamma, velocity) in FROM_STUDY.items():
        if not wanted(name):
            continue
        p = study_point(gamma, velocity)
        folder = point_dir(study_dir, p)
        if not (folder / "summary.json").exists():
            print(f"{name}: skipped, study point {folder.name} has not finished yet")
            continue
        if not (folder / "timeseries.h5").exists():  # restored from an archive: run it again, the same bits
            agglomerate = study_agglomerate(name, gamma)
            folder = Path(args.output) / p.name
            print(f"{name}: study point {p.name} holds no time series or snapshots (restored from an archive); "
                  f"running it again -> {folder}")
            impact(agglomerate, velocity, output=folder, resume=True, progress=True,
                   **(study.impact_settings(p) | {"threads": args.threads}))
        if name == "fig6":
            save(vertical_velocity_figure(folder), "fig6_vertical_velocity")
        elif name == "fig9":
            save(force_network_panels_figure(folder, FIG9_TIMES, ("net", "tensile", "compressive")),
                 "fig9_force_network")
        else:  # Figs 8 and 12: (a) the final fragments, (b)-(e) the time series
            fragments, series = fragments_and_time_series(folder)
            save(fragments, f"{name}a_fragments")
            save(series, f"{name}b-e_time_series")


if __name__ == "__main__":
    main()
