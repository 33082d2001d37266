"""Batch-first trees: the operations the closed loop needs on a controller's state.

A controller's state (`bvphys.model.protocol`) is the class's own: None, an array,
a frozen dataclass of arrays (the filter's `FilterState`,
the seeker's `SeekerState`), or tuples, lists and dicts of
those. Every array leaf is batch-first: row ``b`` belongs to vehicle ``b``. The loop
never looks inside: it copies a state, keeps the rows of stopped vehicles
(`where`), takes and puts the rows of a few vehicles (an environment's resets)
through the functions here, as JAX's ``tree_map`` does for pytrees.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError


def tree_map(fn: Callable[..., Any], tree: Any, *rest: Any) -> Any:
    """``fn`` applied to every array leaf of ``tree`` (and the matching leaves of
    ``rest``, trees of the same structure); None stays None. Dataclasses are rebuilt
    with `dataclasses.replace` (frozen ones too), tuples, lists and dicts as such."""
    if tree is None:
        return None
    if isinstance(tree, np.ndarray):
        return fn(tree, *rest)
    if dataclasses.is_dataclass(tree) and not isinstance(tree, type):
        changes = {
            f.name: tree_map(fn, getattr(tree, f.name), *(getattr(r, f.name) for r in rest))
            for f in dataclasses.fields(tree)
            if f.init
        }
        return dataclasses.replace(tree, **changes)
    if isinstance(tree, tuple | list):
        out = [tree_map(fn, t, *(r[i] for r in rest)) for i, t in enumerate(tree)]
        return type(tree)(out) if not hasattr(tree, "_fields") else type(tree)(*out)
    if isinstance(tree, dict):
        return {k: tree_map(fn, v, *(r[k] for r in rest)) for k, v in tree.items()}
    raise BvphysError(
        f"a controller's state holds {type(tree).__name__}: a state must be None, arrays "
        "(batch-first) or dataclasses, tuples, lists and dicts of them"
    )


def leaves(tree: Any) -> list[NDArray[Any]]:
    """The array leaves of ``tree``, in order."""
    out: list[NDArray[Any]] = []

    def keep(a: NDArray[Any]) -> NDArray[Any]:
        out.append(a)
        return a

    tree_map(keep, tree)
    return out


def copy(tree: Any) -> Any:
    """The same tree in new arrays."""
    return tree_map(np.copy, tree)


def where(mask: NDArray[np.bool_], new: Any, old: Any) -> Any:
    """Row ``b`` of ``new`` where ``mask[b]``, else of ``old`` (``mask (B,)``): a stopped
    vehicle keeps its state."""

    def pick(a: NDArray[Any], b: NDArray[Any]) -> NDArray[Any]:
        return np.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), a, b)

    return tree_map(pick, new, old)


def take(tree: Any, rows: NDArray[np.intp]) -> Any:
    """The rows ``rows`` of every leaf (a sub-batch)."""
    return tree_map(lambda a: a[rows], tree)


def put(tree: Any, rows: NDArray[np.intp], part: Any) -> Any:
    """``tree`` with the rows ``rows`` of every leaf replaced by ``part``'s (in new
    arrays: the original is not changed)."""

    def place(a: NDArray[Any], b: NDArray[Any]) -> NDArray[Any]:
        out = np.array(a, copy=True)
        out[rows] = b
        return out

    return tree_map(place, tree, part)


def batch_size(tree: Any) -> int | None:
    """The common leading size of the leaves (None for a tree without leaves); a tree
    whose leaves disagree is refused."""
    sizes = {a.shape[0] if a.ndim else -1 for a in leaves(tree)}
    if not sizes:
        return None
    if len(sizes) != 1 or -1 in sizes:
        raise BvphysError(
            "a controller's state must be batch-first: every array with one row per "
            f"vehicle (leading sizes {sorted(sizes)})"
        )
    return sizes.pop()


def nbytes(tree: Any) -> int:
    """Bytes held by the leaves."""
    return sum(a.nbytes for a in leaves(tree))
