"""The parts of the task-spec schema derived from the op and shape registries (docs/method.md §4.1).

:class:`ObservationSpec` gets its ``op`` choices and one field per op parameter from
:data:`robconf.scoring.ops.OPS`; an arc is a discriminated union on ``shape`` of one model
per shape of :data:`robconf.scoring.shapes.SHAPES` (its parameters are its fields, required
ones required). Adding an op or a shape class therefore extends the schema, its checks and
its messages without an edit here.
"""

from __future__ import annotations

import difflib
import math
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, create_model

from .._util import parse_address
from ..exceptions import SpecError, UsageError
from .conditions import Condition
from .ops import OPS, SIGNAL_ADDRESS, Op
from .shapes import SHAPES, Shape, bind_shape

__all__ = ["ObservationSpec", "ArcSpec", "ARC_MODELS", "check_observation", "check_arc", "shape_choices",
           "Number", "SpecModel"]

Number = float  # strict mode: int and float accepted, strings and booleans are not


class SpecModel(BaseModel):
    """Base of every spec model: unknown keys refused, strict types, finite numbers.

    Every number of a spec is finite: .inf and .nan are refused where they are written.
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=False, allow_inf_nan=False)


def _choices(names: list[str]) -> str:
    """``a, b or c``: the form of pydantic's literal message, quotes removed."""
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def shape_choices() -> str:
    """The registered shape names as a message lists them (``linear, step, ... or constant``).

    Returns
    -------
    str
    """
    return _choices(list(SHAPES))


# --------------------------------------------------------------------------- observations
if TYPE_CHECKING:
    OpName = str
    ResampleName = str
else:
    OpName = Literal[tuple(OPS)]
    ResampleName = Literal["latest", "mean"]


class _ObservationBase(SpecModel):
    """One observation: a signal, an op and its parameters (docs/method.md §4.1)."""

    signal: str
    op: OpName = "value"
    resample: ResampleName = "latest"

    @property
    def op_class(self) -> type[Op]:
        """The registered :class:`~robconf.scoring.ops.Op` of ``op``."""
        return OPS[self.op]

    def op_params(self) -> dict[str, Any]:
        """The op's parameters as written (absent ones None).

        Returns
        -------
        dict
        """
        return {key: getattr(self, key) for key in self.op_class.params}


def _op_fields() -> dict[str, Any]:
    """One optional field per op parameter name (ops sharing a name share its type)."""
    fields: dict[str, Any] = {}
    for op in OPS.values():
        for key, param in op.params.items():
            if key in fields and fields[key][0] != param.annotation | None:
                raise TypeError(f"op {op.name} declares {key} with another type than an earlier op")
            fields[key] = (param.annotation | None, None)
    return fields


if TYPE_CHECKING:
    class ObservationSpec(_ObservationBase):
        """The observation model; its op-parameter fields come from the registry at run time."""

        def __getattr__(self, name: str) -> Any: ...
else:
    ObservationSpec = create_model("ObservationSpec", __base__=_ObservationBase, __module__=__name__,
                                   __doc__=_ObservationBase.__doc__, **_op_fields())

#: every op parameter field, in registry order (the order the key checks report them)
_OP_KEYS = tuple(_op_fields())


def check_observation(obs: ObservationSpec, base: str) -> None:
    """The checks of one observation beyond the field types: its address, the keys its op takes.

    Parameters
    ----------
    obs : ObservationSpec
    base : str
        Its place, ``observations.<name>``.

    Raises
    ------
    SpecError
    """
    if not SIGNAL_ADDRESS.match(obs.signal.strip()):
        raise SpecError(f"bad signal address {obs.signal!r}", f"{base}.signal",
                        "use stream/signal, stream/signal[i], stream/signal[a:b] or /group/dataset")
    try:
        parse_address(obs.signal)  # a range a:b with b <= a selects nothing
    except UsageError as exc:
        raise SpecError(exc.what, f"{base}.signal", exc.hint) from None
    op = obs.op_class
    takes = [k for k, p in op.params.items() if p.required] + [k for k, p in op.params.items() if not p.required]
    for key in _OP_KEYS:
        value = getattr(obs, key)
        param = op.params.get(key)
        if param is not None and param.required and value is None:
            raise SpecError(f"is required by op {op.name}", f"{base}.{key}")
        if param is None and value is not None:
            raise SpecError(f"unknown key for op {op.name}", f"{base}.{key}",
                            f"{op.name} takes " + (", ".join(takes) or "no parameters"))
    op.check(obs.op_params(), base, obs.resample if "resample" in obs.model_fields_set else None)


# --------------------------------------------------------------------------- arcs
class _ArcBase(SpecModel):
    """A reward or penalty arc: the observation it reads, its shape, its gate ``when``."""

    observe: str
    shape: str
    max: Annotated[Number, Field(ge=0)] | None = None
    when: str | None = None

    _when: Condition | None = PrivateAttr(default=None)

    @property
    def condition(self) -> Condition | None:
        """The parsed ``when`` (None: always open)."""
        return self._when

    @property
    def shape_class(self) -> type[Shape]:
        """The registered :class:`~robconf.scoring.shapes.Shape` of ``shape``."""
        return SHAPES[self.shape]

    def params(self) -> dict[str, Any]:
        """The shape's parameters, defaults filled in.

        Returns
        -------
        dict
        """
        return {key: getattr(self, key) for key in self.shape_class.params}

    def amount(self, x: np.ndarray, m: float) -> np.ndarray:
        """The arc's amount at observation values ``x`` with maximum ``m`` (for plots).

        Parameters
        ----------
        x : ndarray
        m : float

        Returns
        -------
        ndarray
        """
        return bind_shape(self.shape, m, self.params())(np.asarray(x, dtype=np.float64))


def _arc_model(shape: type[Shape]) -> type[_ArcBase]:
    fields: dict[str, Any] = {"shape": (Literal[shape.name], ...)}
    for key, param in shape.params.items():
        fields[key] = (param.annotation, ...) if param.required else (param.annotation, param.default)
    name = "".join(part.title() for part in shape.name.split("_")) + "Arc"
    return create_model(name, __base__=_ArcBase, __module__=__name__,
                        __doc__=f"An arc of shape {shape.name}: {(shape.__doc__ or '').strip()}", **fields)


#: one arc model per registered shape
ARC_MODELS: dict[str, type[_ArcBase]] = {name: _arc_model(cls) for name, cls in SHAPES.items()}

if TYPE_CHECKING:
    ArcSpec = _ArcBase
else:
    ArcSpec = Annotated[Union[tuple(ARC_MODELS.values())], Field(discriminator="shape")]  # noqa: UP007


def check_arc(arc: ArcSpec, where: str) -> None:
    """The checks of one arc beyond the field types: finite numbers, the shape's own checks.

    Parameters
    ----------
    arc : ArcSpec
    where : str
        Its place, ``components.<c>.<penalties|rewards>[i]``.

    Raises
    ------
    SpecError
    """
    params = arc.params()
    for key, value in params.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise SpecError("must be a finite number", f"{where}.{key}")
    if arc.max is not None and not math.isfinite(arc.max):
        raise SpecError("must be a finite number", f"{where}.max")
    arc.shape_class.check(params, where)


def arc_error(loc: tuple, kind: str, ctx: dict) -> tuple[tuple, str, str | None] | None:
    """The message of a pydantic error inside an arc's tagged union, or None for another error.

    Parameters
    ----------
    loc : tuple
        pydantic's location (``(..., "penalties", 0, "linear", "full")``).
    kind : str
        pydantic's error type.
    ctx : dict
        pydantic's error context.

    Returns
    -------
    (loc, what, hint) or None
        The location without the union's tag.
    """
    for i in range(1, len(loc)):
        if isinstance(loc[i - 1], int) and loc[i] in ARC_MODELS and len(loc) > 2 and \
                loc[i - 2] in ("penalties", "rewards"):
            tag = str(loc[i])
            clean = loc[:i] + loc[i + 1:]
            shape = SHAPES[tag]
            key = clean[-1] if len(clean) > i else None
            if kind == "missing" and key in shape.params:
                return clean, f"is required by shape {tag}", None
            if kind == "extra_forbidden":
                keys = list(ARC_MODELS[tag].model_fields)
                close = difflib.get_close_matches(str(key), keys, n=1)
                mean = f"did you mean {close[0]!r}? " if close else ""
                if any(key in other.params for other in SHAPES.values()):  # a parameter of another shape
                    return clean, f"unknown key for shape {tag}", mean + f"{tag} takes " + (
                        ", ".join(shape.params) or "no parameters")
                return clean, "unknown key", mean + "keys: " + ", ".join(keys)
            return clean, "", None
    if kind == "union_tag_invalid" and loc[-2:-1] and loc[-2] in ("penalties", "rewards"):
        return loc + ("shape",), "must be one of " + shape_choices(), None
    if kind == "union_tag_not_found" and loc[-2:-1] and loc[-2] in ("penalties", "rewards"):
        return loc + ("shape",), "is required", None
    return None
