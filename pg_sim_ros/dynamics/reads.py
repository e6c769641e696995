"""Results computed from a configuration, remembered by the values of the keys the computation read.

A computation that reads a configuration only through ``values[key]`` is a function of the values it read: any
configuration with the same values at those keys takes the same branches, reads the same keys and gets the same
result (the other arguments the same objects). :class:`ReadKeys` records the keys read (and whether the mapping
was iterated over, after which nothing can be said); :class:`ReadMemo` keeps a few results with the values they
read, so that e.g. a speed schedule, which rebuilds the model every 40 ms with only the sun speed changed, reuses
what of the model does not read the speed (:meth:`DynamicModel.from_values
<pg_sim_ros.dynamics.model.DynamicModel.from_values>`), and :mod:`pg_sim_ros.simulation.changes` finds the keys
the cross-parameter rules read.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any, Generic, TypeVar

__all__ = ["ReadKeys", "ReadMemo", "same_value"]

R = TypeVar("R")


class ReadKeys(Mapping[str, Any]):
    """A configuration's values that remember the keys read, in order, with their values (:attr:`read`);
    iterating or taking the length marks :attr:`iterated` (every key may then matter)."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        self._values = values
        self.read: dict[str, Any] = {}
        self.iterated = False

    def __getitem__(self, key: str) -> Any:
        value = self._values[key]
        self.read.setdefault(key, value)
        return value

    def __iter__(self) -> Iterator[str]:
        self.iterated = True
        return iter(self._values)

    def __len__(self) -> int:
        self.iterated = True
        return len(self._values)


def same_value(a: Any, b: Any) -> bool:
    """Whether two configuration values are the same: one object, or equal, of one type, and for floats (or
    tuples of them) with the same text (``-0.0`` is not ``0.0``; NaN only as one object)."""
    if a is b:
        return True
    if type(a) is not type(b) or not a == b:
        return False
    return not isinstance(a, (float, tuple)) or repr(a) == repr(b)


class ReadMemo(Generic[R]):
    """The last ``size`` results of ``function(values, *objects)``, each kept with the values it read.

    :meth:`__call__` returns a result kept for the same ``objects`` (by identity) whose read values ``values``
    has too (:func:`same_value`), else computes it with ``values`` wrapped in :class:`ReadKeys` and keeps it,
    unless the computation iterated over the mapping. Only for computations that read nothing but the mapping
    and the objects, and whose results are not modified by their users (they are shared).
    """

    def __init__(self, function: Callable[..., R], size: int = 8) -> None:
        self._function = function
        self._size = size
        self._kept: list[tuple[tuple[Any, ...], dict[str, Any], R]] = []

    def __call__(self, values: Mapping[str, Any], *objects: Any) -> R:
        for kept_objects, read, result in reversed(self._kept):
            if len(kept_objects) == len(objects) and all(a is b for a, b in zip(kept_objects, objects)) \
                    and all(same_value(values[key], value) for key, value in read.items()):
                return result
        reads = ReadKeys(values)
        result = self._function(reads, *objects)
        if not reads.iterated:
            self._kept.append((objects, reads.read, result))
            del self._kept[:-self._size]
        return result

    def clear(self) -> None:
        """Forget every result kept."""
        self._kept.clear()
