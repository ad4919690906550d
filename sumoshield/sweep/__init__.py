"""Scenario sweeps: many independent runs over a grid, on a process pool or Dask.

A sweep file (:mod:`~sumoshield.sweep.config`) names the grid; every grid point
is one :func:`~sumoshield.runtime.loop.run` (:mod:`~sumoshield.sweep.task`);
a backend (:mod:`~sumoshield.sweep.backends`) runs the points; every finished
run is written at once as its own Parquet part (:mod:`~sumoshield.sweep.store`),
so an interrupted sweep loses nothing and a rerun finishes the rest; the
summary (:mod:`~sumoshield.sweep.summary`) aggregates the rows.
"""
