"""The engine layer: particle fields and neighbour lists (``fields``), the effects and
integrators (``physics``), the :class:`~tisph.engine.model.Model` they compose and the
:class:`~tisph.engine.simulation.Simulation` that advances it. It imports only the base
layer; nothing here knows a scene, a file format or the command line."""
