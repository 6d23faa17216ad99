"""One small registry type for everything chosen by name (policies, experiments, worlds,
executors, objects, object sets, strategies): a mapping whose unknown names are a one-line
:class:`~grasp_cell.errors.ConfigError` that lists the valid ones."""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Iterator, Mapping, MutableMapping
from typing import Any, Generic, TypeVar

from grasp_cell.errors import ConfigError

__all__ = ["Registry"]

T = TypeVar("T")
_MISSING: Any = object()


class Registry(MutableMapping[str, T], Generic[T]):
    """Named entries in the order they were added.

    ``what`` names an entry in the error (``"--policy"``, ``"object"``); ``hint`` is added to it
    (e.g. how to give something that is not registered). ``registry[name]`` of an unknown name
    raises a :class:`~grasp_cell.errors.ConfigError` (exactly that type, so that it crosses a
    Ray task as itself): ``"--policy 'nope': choose one of s1, s2, ..."``; ``get``, ``in`` and
    ``setdefault`` behave as on a dict.
    """

    def __init__(self, what: str, entries: Iterable[tuple[str, T]] | Mapping[str, T] = (), *,
                 hint: str = "") -> None:
        self.what, self.hint = what, hint
        self._entries: dict[str, T] = dict(entries)

    def __getitem__(self, name: str) -> T:
        try:
            return self._entries[name]
        except KeyError:
            raise ConfigError(self.unknown(name)) from None

    def get(self, name: str, default: Any = None) -> Any:
        """The entry ``name``, or ``default``."""
        return self._entries.get(name, default)

    def setdefault(self, name: str, default: Any = None) -> Any:
        """The entry ``name``; ``default`` is added first where there is none."""
        return self._entries.setdefault(name, default)

    def pop(self, name: str, default: Any = _MISSING) -> Any:
        """Remove and return the entry ``name`` (``default`` where there is none, if given)."""
        if default is _MISSING:
            self[name]  # an unknown name lists the valid ones
            return self._entries.pop(name)
        return self._entries.pop(name, default)

    def unknown(self, name: object) -> str:
        """The error message for ``name``, which is not registered; the close names (difflib)
        last, as a question."""
        close = difflib.get_close_matches(str(name), list(self._entries), n=3, cutoff=0.5)
        ask = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
        return f"{self.what} {name!r}: choose one of {', '.join(self._entries)}{self.hint}{ask}"

    def __setitem__(self, name: str, entry: T) -> None:
        self._entries[name] = entry

    def __delitem__(self, name: str) -> None:
        del self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def names(self) -> tuple[str, ...]:
        """The registered names, in order."""
        return tuple(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.what!r}, {list(self._entries)})"
