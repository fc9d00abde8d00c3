"""Scene parameters: typed, documented, validated before anything runs.

Every scene parameter and every effect switch is a ``Param``; ``--set name=value`` goes
through :func:`resolve`, which refuses unknown names and bad values with a ``UserError``
(one line, exit status 2).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any

from tisph.base.errors import UserError

ONOFF = {"on": True, "off": False, "true": True, "false": False, "yes": True, "no": False,
         "1": True, "0": False}


@dataclass(frozen=True)
class Param:
    """A typed, documented, range-checked parameter, as ``--set name=value`` and
    ``tisph.run(params=...)`` give it. ``kind``: ``float``, ``int``, ``onoff`` (a boolean,
    given as on/off, true/false, 1/0), ``choice`` (one of ``choices``), ``str`` or
    ``floats`` (a comma-separated list); ``min``/``max`` bound a number (exclusive where
    ``min_exclusive``/``max_exclusive``); ``unit`` is shown by ``--explain``. A value out of
    kind or range is refused with a one-line message naming the parameter."""

    default: Any
    doc: str
    kind: str = "float"  # float | int | onoff | choice | str | floats
    choices: tuple = ()
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    unit: str = ""

    def parse(self, name: str, raw: Any) -> Any:
        if isinstance(raw, str):
            raw = raw.strip()
        try:
            if self.kind == "float":
                val = float(raw)
                if not math.isfinite(val):
                    raise ValueError
            elif self.kind == "int":
                if isinstance(raw, float) and not raw.is_integer():
                    raise ValueError
                val = int(raw)
            elif self.kind == "onoff":
                if isinstance(raw, bool):
                    val = raw
                else:
                    key = str(raw).lower()
                    if key not in ONOFF:
                        raise ValueError
                    val = ONOFF[key]
            elif self.kind == "choice":
                val = str(raw).lower()
                if val == "off" and "off" not in self.choices and "none" in self.choices:
                    val = "none"
                if val not in self.choices:
                    raise UserError(f"choose one of {', '.join(self.choices)}",
                                    setting=(name, raw))
            elif self.kind == "floats":
                if isinstance(raw, (list, tuple)):
                    val = [float(v) for v in raw]
                else:
                    val = [float(v) for v in str(raw).split(",") if v.strip()]
                if not val or not all(math.isfinite(v) for v in val):
                    raise ValueError
            else:
                val = str(raw)
        except UserError:
            raise
        except (TypeError, ValueError):
            want = {"float": "a number", "int": "an integer", "onoff": "on or off",
                    "floats": "comma-separated numbers", "str": "text"}.get(self.kind, self.kind)
            raise UserError(f"expected {want}", setting=(name, raw)) from None
        if self.kind in ("float", "int"):
            self.check_range(name, val)
        if self.kind == "floats":
            for v in val:
                self.check_range(name, v)
        return val

    def check_range(self, name: str, val: float) -> None:
        lo, hi = self.min, self.max
        if lo is not None and (val < lo or (self.min_exclusive and val == lo)):
            rel = ">" if self.min_exclusive else ">="
            raise UserError(f"must be {rel} {lo} ({self.doc})", setting=(name, val))
        if hi is not None and (val > hi or (self.max_exclusive and val == hi)):
            rel = "<" if self.max_exclusive else "<="
            raise UserError(f"must be {rel} {hi} ({self.doc})", setting=(name, val))

    def describe(self) -> str:
        s = f"{self.kind}"
        if self.choices:
            s += " {" + "|".join(self.choices) + "}"
        if self.min is not None or self.max is not None:
            lo = "(" if self.min_exclusive else "["
            hi = ")" if self.max_exclusive else "]"
            s += f" {lo}{self.min if self.min is not None else '-inf'}, " \
                 f"{self.max if self.max is not None else 'inf'}{hi}"
        return s


def parse_assignments(items: list[str] | None) -> dict[str, str]:
    """``["a=1", "b=off"]`` → ``{"a": "1", "b": "off"}``; refuses malformed items."""
    out: dict[str, str] = {}
    for item in items or []:
        if "=" not in item:
            raise UserError(f"--set {item}: expected name=value (e.g. --set re=100)")
        name, value = item.split("=", 1)
        name = name.strip().replace("-", "_")
        if not name:
            raise UserError(f"--set {item}: missing parameter name before '='")
        out[name] = value
    return out


def resolve(specs: dict[str, Param], given: dict[str, Any], scene: str) -> dict[str, Any]:
    """Defaults overlaid with ``given``; unknown names are refused with a suggestion."""
    params = {k: p.default for k, p in specs.items()}
    for name, raw in given.items():
        if name not in specs:
            close = difflib.get_close_matches(name, list(specs), n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise UserError(f"scene {scene} has no parameter {name!r}{hint}; "
                            f"`python -m tisph {scene} --explain` lists them")
        params[name] = specs[name].parse(name, raw)
    return params
