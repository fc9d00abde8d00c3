"""Published mean reattachment lengths of the turbulent backward-facing step, with sources.

Values as listed in ``docs/references.md``, from Ting, Prakash, Cleary & Thompson
(ANZIAM J. 47, 2006), Table 1. All lengths are x_R/h, in step heights from the step corner.

Velocity profiles: no reference velocity-profile data (Kim, Kline & Johnston 1980, the
measurements behind the paper's Figs 2 and 4) are available in this repository, so the profile
figures are drawn without a reference (``reference=None`` in
:func:`tisph.cases.bfs.profiles.plot_profiles`); :data:`VELOCITY_PROFILE_REFERENCE` is None to say
so explicitly.
"""

from __future__ import annotations

import copy

__all__ = [
    "KIM_1980_REATTACHMENT",
    "KIM_1980_UNCERTAINTY",
    "REATTACHMENT_REFERENCES",
    "VELOCITY_PROFILE_REFERENCE",
    "table1_reference_rows",
    "reference_rows",
]

#: Kim, Kline & Johnston (1980), J. Fluids Eng. 102:302 -- mean reattachment, x_R/h
KIM_1980_REATTACHMENT = 7.0
#: ... and its quoted uncertainty, +- h
KIM_1980_UNCERTAINTY = 1.0

#: no velocity profile data are available in the repository (see the module docstring)
VELOCITY_PROFILE_REFERENCE = None

_SAME = {"Re": "132,000 on H2 (44,000 on h)", "expansion_ratio": 1.5}
_TING = "Ting, Prakash, Cleary & Thompson 2006, ANZIAM J. 47 (EMAC2005), Table 1"

#: every published value, one dict per row. Keys: ``case`` (label), ``source`` (citation),
#: ``kind`` ("experiment" | "RANS" | "SPH" | "DNS"), ``L_over_h``, ``uncertainty`` (+- h or
#: None), ``N`` (SPH particle count or None), ``Re``, ``expansion_ratio``, ``in_table1`` (listed
#: in the paper's Table 1), ``note``.
REATTACHMENT_REFERENCES: tuple[dict, ...] = (
    {"case": "Experiment, Kim et al.", "source": "Kim, Kline & Johnston 1980, J. Fluids Eng. "
     "102:302", "kind": "experiment", "L_over_h": 7.0, "uncertainty": 1.0, "N": None, **_SAME,
     "in_table1": True, "note": "the reference the paper compares against"},
    {"case": "Non-linear k-epsilon, Speziale & Ngo", "source": "Speziale & Ngo 1988, Int. J. "
     "Engng Sci.", "kind": "RANS", "L_over_h": 6.4, "uncertainty": None, "N": None, **_SAME,
     "in_table1": True, "note": ""},
    {"case": "Standard k-epsilon (wall functions)", "source": "Thangam & Speziale 1991, as "
     "quoted", "kind": "RANS", "L_over_h": 6.0, "uncertainty": None, "N": None, **_SAME,
     "in_table1": False, "note": "approximate (~6.0)"},
    {"case": "Standard SPH: N = 40062", "source": _TING, "kind": "SPH", "L_over_h": 5.86,
     "uncertainty": None, "N": 40062, **_SAME, "in_table1": True, "note": "2D, no SPS model"},
    {"case": "Standard SPH: N = 160122", "source": _TING, "kind": "SPH", "L_over_h": 11.24,
     "uncertainty": None, "N": 160122, **_SAME, "in_table1": True, "note": "2D, no SPS model"},
    {"case": "Standard SPH: N = 360482", "source": _TING, "kind": "SPH", "L_over_h": 16.65,
     "uncertainty": None, "N": 360482, **_SAME, "in_table1": True,
     "note": "2D, no SPS model; two bubbles in the mean streamlines"},
    {"case": "SPH & Smagorinsky: N = 40062", "source": _TING, "kind": "SPH", "L_over_h": 4.87,
     "uncertainty": None, "N": 40062, **_SAME, "in_table1": True,
     "note": "C_S = 0.2, filter width = smoothing length, wall functions"},
    {"case": "SPH & Smagorinsky: N = 160122", "source": _TING, "kind": "SPH", "L_over_h": 10.00,
     "uncertainty": None, "N": 160122, **_SAME, "in_table1": True,
     "note": "C_S = 0.2, filter width = smoothing length, wall functions"},
    {"case": "SPH & Smagorinsky: N = 360482", "source": _TING, "kind": "SPH", "L_over_h": 13.60,
     "uncertainty": None, "N": 360482, **_SAME, "in_table1": True,
     "note": "C_S = 0.2, filter width = smoothing length, wall functions"},
    {"case": "DNS, Le, Moin & Kim", "source": "Le, Moin & Kim 1997, J. Fluid Mech. 330:349",
     "kind": "DNS", "L_over_h": 6.28, "uncertainty": None, "N": None, "Re": "5,100 on h",
     "expansion_ratio": 1.2, "in_table1": False,
     "note": "3D; instantaneous reattachment 5-8 h; different Re and expansion ratio"},
    {"case": "Experiment, Driver & Seegmiller", "source": "Driver & Seegmiller 1985 (NASA "
     "Turbulence Modeling Resource)", "kind": "experiment", "L_over_h": 6.26,
     "uncertainty": 0.10, "N": None, "Re": "about 36,000 on h", "expansion_ratio": 1.125,
     "in_table1": False, "note": "different Re and expansion ratio"},
)


def table1_reference_rows(*, only_table1: bool = False) -> list[dict]:
    """Rows for a reattachment-length comparison table like the paper's Table 1.

    By default every published value of :data:`REATTACHMENT_REFERENCES` is returned (the
    paper's Table 1 -- Kim et al. 7.00, Speziale & Ngo 6.4, standard SPH 5.86 / 11.24 / 16.65,
    SPH & Smagorinsky 4.87 / 10.00 / 13.60 for N = 40062 / 160122 / 360482 -- plus standard
    k-epsilon ~6.0, Le, Moin & Kim 6.28 and Driver & Seegmiller 6.26, whose ``in_table1`` is
    False); ``only_table1=True`` keeps the rows of Table 1 in its order. Copies are returned, so
    the caller may add its own columns.
    """
    return [copy.deepcopy(r) for r in REATTACHMENT_REFERENCES if r["in_table1"] or not only_table1]


def reference_rows(kind: str | None = None) -> list[dict]:
    """Copies of the reference rows, optionally only those of one ``kind``."""
    return [copy.deepcopy(r) for r in REATTACHMENT_REFERENCES if kind is None or r["kind"] == kind]
