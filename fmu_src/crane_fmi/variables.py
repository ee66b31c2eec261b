"""Table-driven description of the variables of one FMU.

One ``VariableTable`` per FMU feeds the pythonfmu registration
(:mod:`crane_fmi.slave_base`), the model-description post-processing
(:mod:`crane_fmi.model_description`), the documentation and the tests.
The value reference of a variable is its position in the table.
"""
from __future__ import annotations

from typing import Iterable, Iterator, NamedTuple, Optional, Sequence, Tuple, Union

from .units import unit_definition

CAUSALITIES = ("input", "output", "parameter")
VARIABILITIES = ("fixed", "tunable", "discrete", "continuous")
TYPES = ("Real", "Integer", "Boolean")


class _VariableFields(NamedTuple):
    name: str
    causality: str
    type: str = "Real"
    unit: Optional[str] = "1"
    description: str = ""
    start: Union[float, int, bool] = 0.0
    variability: Optional[str] = None
    min: Optional[float] = None
    max: Optional[float] = None
    depends_on: Union[str, Tuple[str, ...]] = "all"


class Variable(_VariableFields):
    """One scalar FMU variable (immutable: a NamedTuple, not a dataclass, which would
    cost a fresh FMU process some 3 ms of its start-up to import and build).

    Parameters
    ----------
    name : str
        Structured FMI name, e.g. ``"cylinder.force"`` or ``"q[3]"``.
    causality : {"input", "output", "parameter"}
    type : {"Real", "Integer", "Boolean"}
    unit : str
        SI unit symbol from :data:`crane_fmi.units.SI_UNITS` (Real only; ``"1"``
        for dimensionless); ``None`` for Integer and Boolean.
    description : str
        One sentence; required (the model description carries it).
    start : float, int or bool
        Start value (required for inputs and parameters; for outputs the value
        before the first step).
    variability : str, optional
        Defaults to ``"fixed"`` for parameters, ``"continuous"`` for Real
        inputs/outputs and ``"discrete"`` for Integer/Boolean ones.
    min, max : float, optional
        Admissible range; checked for parameters and inputs at run time.
    depends_on : "all" or tuple of str
        For outputs: the inputs with direct feedthrough (``()`` for none,
        ``"all"`` for every input).
    """

    __slots__ = ()

    def __new__(cls, name, causality, type="Real", unit="1", description="", start=0.0,
                variability=None, min=None, max=None, depends_on="all"):
        if causality not in CAUSALITIES:
            raise ValueError(f"{name}: causality {causality!r} not in {CAUSALITIES}")
        if type not in TYPES:
            raise ValueError(f"{name}: type {type!r} not in {TYPES}")
        if not description:
            raise ValueError(f"{name}: a description is required")
        if type == "Real":
            unit_definition(unit)  # raises for unknown units
        elif unit not in (None, "1"):
            raise ValueError(f"{name}: only Real variables carry a unit")
        if variability is None:
            variability = _default_variability(causality, type)
        if variability not in VARIABILITIES:
            raise ValueError(f"{name}: variability {variability!r} not in {VARIABILITIES}")
        if type != "Real" and variability == "continuous":
            raise ValueError(f"{name}: only Real variables can be continuous")
        if min is not None and max is not None and min > max:
            raise ValueError(f"{name}: min {min} > max {max}")
        if not isinstance(depends_on, str):
            depends_on = tuple(depends_on)
        elif depends_on != "all":
            raise ValueError(f"{name}: depends_on must be 'all' or a sequence of input names")
        return super().__new__(cls, name, causality, type, unit, description, start, variability,
                               min, max, depends_on)

    def in_range(self, value: float) -> bool:
        """True if ``value`` lies within ``[min, max]`` (bounds that are set)."""
        if self.min is not None and value < self.min:
            return False
        if self.max is not None and value > self.max:
            return False
        return True


def _default_variability(causality: str, type: str) -> str:
    if causality == "parameter":
        return "fixed"
    return "continuous" if type == "Real" else "discrete"


def real_input(name, unit, description, start=0.0, **kw) -> Variable:
    """Shorthand for a continuous Real input."""
    return Variable(name, "input", "Real", unit, description, float(start), **kw)


def real_output(name, unit, description, depends_on=(), start=0.0, **kw) -> Variable:
    """Shorthand for a continuous Real output (no direct feedthrough by default)."""
    return Variable(name, "output", "Real", unit, description, float(start), depends_on=depends_on, **kw)


def real_parameter(name, unit, description, start, min=None, max=None, **kw) -> Variable:
    """Shorthand for a fixed Real parameter with a range."""
    return Variable(name, "parameter", "Real", unit, description, float(start), min=min, max=max, **kw)


def boolean_parameter(name, description, start, **kw) -> Variable:
    """Shorthand for a fixed Boolean parameter."""
    return Variable(name, "parameter", "Boolean", None, description, bool(start), **kw)


def boolean_output(name, description, depends_on=(), start=False, **kw) -> Variable:
    """Shorthand for a discrete Boolean output."""
    return Variable(name, "output", "Boolean", None, description, bool(start), depends_on=depends_on, **kw)


def integer_parameter(name, description, start, min=None, max=None, **kw) -> Variable:
    """Shorthand for a fixed Integer parameter."""
    return Variable(name, "parameter", "Integer", None, description, int(start), min=min, max=max, **kw)


class VariableTable(Sequence):
    """Ordered, name-indexed collection of :class:`Variable`.

    The value reference of a variable is its index in the table.

    Parameters
    ----------
    variables : iterable of Variable
    """

    def __init__(self, variables: Iterable[Variable]):
        self._variables = tuple(variables)
        self._index = {}
        for i, v in enumerate(self._variables):
            if v.name in self._index:
                raise ValueError(f"duplicate variable name {v.name!r}")
            self._index[v.name] = i
        inputs = set(self.names("input"))
        for v in self._variables:
            if v.causality == "output" and v.depends_on != "all":
                unknown = set(v.depends_on) - inputs
                if unknown:
                    raise ValueError(f"{v.name}: depends on unknown inputs {sorted(unknown)}")

    def __getitem__(self, key):
        if isinstance(key, str):
            return self._variables[self._index[key]]
        return self._variables[key]

    def __len__(self) -> int:
        return len(self._variables)

    def __iter__(self) -> Iterator[Variable]:
        return iter(self._variables)

    def __contains__(self, name) -> bool:
        return name in self._index

    def value_reference(self, name: str) -> int:
        """Value reference (= table index) of variable ``name``."""
        return self._index[name]

    def names(self, causality: Optional[str] = None) -> list:
        """Names of all variables, or of those with the given causality, in table order."""
        return [v.name for v in self._variables if causality is None or v.causality == causality]

    def dependencies(self, output: Variable) -> list:
        """Input names an output depends on directly (resolving ``"all"``)."""
        return self.names("input") if output.depends_on == "all" else list(output.depends_on)

    def markdown(self) -> str:
        """The table as a Markdown table (for the docs)."""
        lines = ["| name | causality | type | unit | start | range | description |",
                 "|---|---|---|---|---|---|---|"]
        for v in self._variables:
            rng = "" if v.min is None and v.max is None else f"[{v.min}, {v.max}]"
            lines.append(f"| `{v.name}` | {v.causality} | {v.type} | {v.unit or ''} | {v.start} | {rng} | {v.description} |")
        return "\n".join(lines)
