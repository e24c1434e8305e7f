"""Sweeps: a regime-map study (docs/study.md) expanded into points, run on Dask, collected into one table.

  load_study, Study, PRESETS     the study file (TOML) and its presets ("default", "quick")
  run_study, StudyReport         run the unfinished points (LocalCluster or a scheduler address)
  read_results, results_table    the results table (one row per finished point)
  fit_master_curve, damage_model damage ratio against Delta (paper Fig. 13)
  predict                        regime and damage ratio of a new point from a finished map
"""

from .master_curve import damage_model, fit_master_curve
from .predict import Prediction, predict
from .study import PRESETS, Point, Study, StudyReport, load_study, read_results, results_table, run_study

__all__ = ["PRESETS", "Point", "Prediction", "Study", "StudyReport", "damage_model", "fit_master_curve",
           "load_study", "predict", "read_results", "results_table", "run_study"]
