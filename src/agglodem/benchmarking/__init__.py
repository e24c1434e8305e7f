"""Benchmarks: agglodem's throughput, and the same impacts run in LAMMPS for scale.

`agglodem.benchmarking.lammps` writes a LAMMPS case (data file + input script) from an
agglomerate, runs it on 1 or more MPI ranks and parses the loop time. LAMMPS's JKR breaks bonds
at maximum tension and has no peeling, so these runs compare cost, not physics.
"""
