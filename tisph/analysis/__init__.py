"""Post-processing of the time-averaged backward-facing-step field (Ting et al. 2006, Sec. 6):
reattachment and separation points, statistical steadiness of probes, stream function and
streamline figures, velocity profiles, and the published reference values.

The modules imported here are plain numpy (matplotlib and scipy are imported inside the
functions that need them); the Taichi averaging kernel lives in ``tisph.analysis.averaging`` and
is not imported by this package.
"""

from .profiles import (
    DEFAULT_STATIONS,
    plot_profiles,
    read_profiles_csv,
    velocity_profiles,
    write_profiles_csv,
)
from .reattachment import (
    batch_means_interval,
    instantaneous_reattachment,
    mean_reattachment_length,
    separation_points,
    wall_zero_crossings,
)
from .references import REATTACHMENT_REFERENCES, table1_reference_rows
from .stats import statistically_steady
from .streamlines import plot_streamlines, stream_function

__all__ = [
    "DEFAULT_STATIONS",
    "REATTACHMENT_REFERENCES",
    "batch_means_interval",
    "instantaneous_reattachment",
    "mean_reattachment_length",
    "plot_profiles",
    "plot_streamlines",
    "read_profiles_csv",
    "separation_points",
    "statistically_steady",
    "stream_function",
    "table1_reference_rows",
    "velocity_profiles",
    "wall_zero_crossings",
    "write_profiles_csv",
]
