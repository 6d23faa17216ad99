"""One small registry type for everything chosen by name (policies, experiments, worlds,
executors, objects, object sets, strategies): a mapping whose unknown names are a one-line
:class:`~grasp_cell.errors.ConfigError` that lists the valid ones."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, MutableMapping
from typing import Generic, TypeVar

from grasp_cell.errors import ConfigError

__all__ = ["Registry", "UnknownName"]

T = TypeVar("T")


class UnknownName(ConfigError, KeyError):
    """A name a registry does not hold (a KeyError too, so ``Mapping.get`` and ``in`` work)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class Registry(MutableMapping[str, T], Generic[T]):
    """Named entries in the order they were added.

    ``what`` names an entry in the error (``"--policy"``, ``"object"``); ``hint`` is added to it
    (e.g. how to give something that is not registered). ``registry[name]`` of an unknown name
    raises :class:`UnknownName`: ``"--policy 'nope': choose one of s1, s2, ..."``.
    """

    def __init__(self, what: str, entries: Iterable[tuple[str, T]] | dict[str, T] = (), *,
                 hint: str = "") -> None:
        self.what, self.hint = what, hint
        self._entries: dict[str, T] = dict(entries)

    def __getitem__(self, name: str) -> T:
        try:
            return self._entries[name]
        except KeyError:
            raise UnknownName(self.unknown(name)) from None

    def unknown(self, name: object) -> str:
        """The error message for ``name``, which is not registered."""
        return f"{self.what} {name!r}: choose one of {', '.join(self._entries)}{self.hint}"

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
