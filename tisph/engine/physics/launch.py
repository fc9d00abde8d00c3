"""Consecutive passes in one launch.

On the CPU every kernel launch costs 75-130 µs before its first loop starts, and every
parallel loop about 80 µs more of thread-pool dispatch and join (2 threads,
``benchmarks/results/launch_overhead.md``); a kernel that holds several loops pays the
first part once. A pass that declares its loops as a ``ti.func`` (``Pass.body``) can
therefore share a launch with the passes next to it that do too: the loops still run one
after the other, each over all particles, exactly as the separate kernels did, so the
results are the same bit for bit. The integrators run their step this way (``launches``);
``--explain`` lists each pass with the launch it runs in."""

import taichi as ti

from tisph.engine.physics.effect import Pass


@ti.data_oriented
class SharedLaunch:
    """The bodies of consecutive passes, in order, in one kernel."""

    def __init__(self, passes: list[Pass]):
        if len(passes) < 2 or any(p.body is None for p in passes):
            raise ValueError("a shared launch needs two or more passes that declare a body")
        self.names = [p.name for p in passes]
        self.bodies = [p.body for p in passes]
        self.first = passes[0]
        self.docs = [p.doc for p in passes]
        self.writes_motion = any(p.writes_motion for p in passes)
        self.tracks_displacement = all(p.tracks_displacement for p in passes)

    @ti.kernel
    def run(self, dt: float):
        for body in ti.static(self.bodies):
            body(dt)

    def as_pass(self) -> Pass:
        return Pass("+".join(self.names), self.first.stage, lambda model, dt: self.run(dt),
                    " | ".join(self.docs), writes_motion=self.writes_motion,
                    tracks_displacement=self.tracks_displacement)


def launch_groups(passes: list[Pass]) -> list[list[Pass]]:
    """The passes in launch order, grouped: each run of consecutive passes that declare a
    body is one group, every other pass a group of its own."""
    groups: list[list[Pass]] = []
    for p in passes:
        if p.body is not None and groups and groups[-1][-1].body is not None:
            groups[-1].append(p)
        else:
            groups.append([p])
    return groups


def share_launches(passes: list[Pass]) -> list[Pass]:
    """The passes with every run of two or more consecutive bodies merged into one launch."""
    return [SharedLaunch(g).as_pass() if len(g) > 1 else g[0] for g in launch_groups(passes)]


def launch_of(passes: list[Pass]) -> list[int]:
    """For each pass, the index of the launch ``share_launches`` runs it in."""
    return [k for k, g in enumerate(launch_groups(passes)) for _ in g]
