"""A regime-map study (docs/study.md): a study file, its points, and running them on Dask.

A study is a base configuration (material, contact model, agglomerate, impact settings)
plus axes: impact velocities V, surface energies gamma, and a number of random impact
orientations ("rotations", the paper's four impact locations). Every (gamma, V, rotation)
is one point, run as one `agglodem.impact` in its own folder; one agglomerate per gamma is
prepared from one packing (a family, docs/preparation.md) or read from a folder of `agglodem build` files.

Output folder:

  study.toml              the resolved study (every key, SI units in the key names)
  agglomerates/           gamma_<G>.h5 (one per surface energy) and the shared packing
  points/g<G>_v<V>_r<k>/  one impact run folder per point (summary.json marks it finished)
  results.csv, .parquet   one row per finished point: inputs, Delta and every summary field
  master_curve.json       damage ratio against Delta, fitted (`agglodem.sweeps.master_curve`)
  figures/                `agglodem plot DIR`

Restarting the same study in the same folder skips finished points and continues the
others from their checkpoints (`impact(..., resume=True)`). Changing the axes of a study
adds or drops points; changing anything that decides a point's result (material, contact
model, agglomerate, impact settings, base seed) is refused: that is another study.

Execution: one Dask task per unfinished point on a `distributed.LocalCluster` (one
single-threaded worker process per point) or on an existing scheduler. A task whose
worker dies is rescheduled by the scheduler (up to `retries` worker deaths) and resumes
the point's checkpoint; a task that raises is retried `retries` times; a point that fails
with an agglodem error (bad input, unstable run) is reported and left unfinished.

Modules (this one re-exports their public names):

  study_schema     the study file: sections, keys, validation, the dataclasses, presets, TOML
  study_folder     the output folder: study.toml, point folders, finished points, agglomerates
  study_execution  run_study: the lock, Dask or LocalCluster tasks, retries, resuming
  study_results    the results table (results.csv, results.parquet)
  study_archive    the finished points' small files kept apart from the folder, and restored
  _test_hooks      fault injection for the tests (AGGLODEM_STUDY_KILL_ONCE), off unless set
"""

from .study_execution import StudyReport, check_study, run_study
from .study_folder import (
    AGGLOMERATE_FILE,
    agglomerate_path,
    check_agglomerate,
    is_finished,
    open_output,
    point_dir,
    read_point_summary,
)
from .study_results import INPUT_COLUMNS, read_results, results_table, write_results
from .study_schema import (
    DEFAULT_PRESET,
    MASTER_CURVE_MODELS,
    PRESETS,
    QUICK_PRESET,
    REGIMES,
    AgglomerateSpec,
    AnalysisSpec,
    Axes,
    Execution,
    Point,
    RunSpec,
    Study,
    dumps_toml,
    load_study,
    rotation_seed,
)

__all__ = ["Study", "Point", "AgglomerateSpec", "Axes", "RunSpec", "Execution", "AnalysisSpec", "StudyReport",
           "PRESETS", "load_study", "run_study", "check_study", "open_output", "results_table", "write_results",
           "read_results", "rotation_seed", "point_dir", "is_finished", "agglomerate_path", "dumps_toml"]
