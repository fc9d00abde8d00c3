"""The backward-facing step: the turbulent step of Ting et al. (2006) (``scene``) and the
laminar step of Erturk (2008) (``laminar``), with what only they use — the step's lattice
and walls, its run-time estimate, reattachment and wall-shear analysis, velocity profiles,
streamlines, the report and the published reference values (Kim et al. 1980; Table 1)."""
