"""Engine-independent machinery for frequency sweeps.

:mod:`~pmsmlab.analysis.estimate` extracts one frequency from a sampled record (sinestream
analysis, as a test bench does it), :mod:`~pmsmlab.analysis.executor` runs the points of a
sweep serially, in local processes or on a Dask cluster, and :mod:`~pmsmlab.analysis.cache`
keeps finished points on disk so that an interrupted sweep resumes where it stopped.
"""
