"""The thesis's studies as fast tools (chapters 3 and 4).

* :mod:`~rough_terrain_env.analysis.study_engine`: the chunked study engine (a maneuver over
  the rows of a factor matrix; chunks on disk, resume, local or Ray backend);
* :mod:`~rough_terrain_env.analysis.sobol`: Sobol sensitivity (section 4.3);
* :mod:`~rough_terrain_env.analysis.uncertainty`: uncertainty propagation (section 4.4);
* :mod:`~rough_terrain_env.analysis.obstacle_runs`: the bump, ramp and ditch traversals of
  chapter 3;
* :mod:`~rough_terrain_env.analysis.outcome_bands`: maneuver outcome bands from a snapshot;
* :mod:`~rough_terrain_env.analysis.controllers`: baseline controllers and policies scored on
  the environments;
* :mod:`~rough_terrain_env.analysis.benchmark`: the versioned benchmark suite, levels per task;
* :mod:`~rough_terrain_env.analysis.robustness`: controllers against input uncertainty, Sobol
  indices of their scores;
* :mod:`~rough_terrain_env.analysis.figures`: headless PNG figures like the thesis's.
"""
