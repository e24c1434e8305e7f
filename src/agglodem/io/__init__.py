"""File I/O: atomic writes, versioned HDF5 state files, time series, checkpoints, VTK and LAMMPS snapshots.

This layer computes no physics; everything at the boundary carries its unit (SI).
"""

from agglodem.io.atomic import atomic_path, atomic_write_json, atomic_write_text
from agglodem.io.checkpoint import load_checkpoint, previous_checkpoint_path, save_checkpoint
from agglodem.io.hdf5_state import FORMAT_VERSION, read_header, read_state, write_state
from agglodem.io.timeseries import TimeSeries, TimeSeriesWriter, read_timeseries
from agglodem.io.lammps_dump import write_lammps_dump
from agglodem.io.vtk import write_bonds_vtu, write_particles_vtu, write_pvd, write_quads_vtu

__all__ = [
    "FORMAT_VERSION",
    "TimeSeries",
    "TimeSeriesWriter",
    "atomic_path",
    "atomic_write_json",
    "atomic_write_text",
    "load_checkpoint",
    "previous_checkpoint_path",
    "read_header",
    "read_state",
    "read_timeseries",
    "save_checkpoint",
    "write_bonds_vtu",
    "write_lammps_dump",
    "write_particles_vtu",
    "write_pvd",
    "write_quads_vtu",
    "write_state",
]
