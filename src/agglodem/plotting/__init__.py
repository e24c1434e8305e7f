"""Figures of a run folder (paper Figs 3, 4, 6, 8, 9, 12), drawn with matplotlib's Agg canvas.

`plot_run(run_dir, times=None)` redraws run_dir/figures/ from the files of a finished (or
running) impact: the time series, the final fragments and the force network of each snapshot.
`agglodem.plotting.paper` draws across snapshots and runs: one multi-panel force-network
figure per run, fragment velocities at one time (paper Figs 3, 4, 6, 9, 10, 11).
Plotting only reads run files; it never imports the engine.
"""

from .run import plot_run, select_snapshots, slice_centre

__all__ = ["plot_run", "select_snapshots", "slice_centre"]
