"""Hypothesis draws built from the op and shape registries, so the property tests cover a new
op or shape class without being edited (robconf/scoring/ops.py, shapes.py)."""

from __future__ import annotations

from hypothesis import assume
from hypothesis import strategies as st

from robconf.exceptions import SpecError
from robconf.scoring.shapes import SHAPES


def draw_shape_params(draw, name: str, floats: st.SearchStrategy[float], tries: int = 20) -> dict:
    """Valid parameters of the registered shape ``name``, drawn from its declared types.

    Float parameters are drawn from ``floats``, in declaration order sorted or not (so ordered
    parameters such as low < high, left < peak < right are often valid); booleans freely; list
    parameters share one length, the first sorted and distinct (the points), the others in [0, 1].
    A draw the shape's own :meth:`check` refuses is drawn again; after ``tries`` the example is
    rejected.
    """
    shape = SHAPES[name]
    for _ in range(tries):
        numbers = [k for k, p in shape.params.items() if p.annotation is float]
        values = [draw(floats) for _ in numbers]
        if draw(st.booleans()):
            values.sort()
        params: dict = dict(zip(numbers, values))
        lists = [k for k, p in shape.params.items() if p.annotation == list[float]]
        if lists:
            n = draw(st.integers(2, 5))
            params[lists[0]] = sorted(draw(st.lists(floats, min_size=n, max_size=n, unique=True)))
            for k in lists[1:]:
                params[k] = draw(st.lists(st.floats(0, 1), min_size=n, max_size=n))
        for k, p in shape.params.items():
            if p.annotation is bool:
                params[k] = draw(st.booleans())
        params = {k: params[k] for k in shape.params}
        try:
            shape.check(params, "arc")
        except SpecError:
            continue
        return params
    assume(False)
    raise AssertionError("unreachable")
