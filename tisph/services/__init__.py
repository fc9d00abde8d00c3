"""The services layer: what any scene's run uses beside the engine — files (``io``),
pictures (``render``), generic post-processing (``analysis``), case geometry
(``geometry``) and the run's safety nets (``reliability``: lock, signals, checkpoints,
instability watch). Services import the engine and the base, never a case or the
application."""
