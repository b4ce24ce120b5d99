"""The one walker of JSON-like trees (dicts and lists of numbers) for the oracle's vectors and checker.

A tree is a number (or any other leaf), a list or tuple of trees, or a dict of trees. A leaf's path is
the tuple of keys and indices leading to it. :func:`leaves` visits the leaves in order (depth first,
dict and list order) without recursion, so that a file nested a million deep is refused rather than
overflowing the stack; the others build on it or are its single-step inverses.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["TreePath", "TooDeep", "leaves", "map_leaves", "get", "replace"]

TreePath = tuple  # of dict keys (str) and list indices (int)

_CONTAINERS: tuple[type, ...] = (dict, list, tuple)


class TooDeep(ValueError):
    """A tree nested deeper than the ``max_depth`` given to :func:`leaves`."""


def _children(node: Any) -> list[tuple[Any, Any]]:
    return list(node.items()) if isinstance(node, dict) else list(enumerate(node))


def leaves(tree: Any, containers: tuple[type, ...] = _CONTAINERS,
           max_depth: int | None = None) -> Iterator[tuple[TreePath, Any]]:
    """``(path, leaf)`` of every leaf of ``tree``, in order.

    Parameters
    ----------
    tree : Any
        The tree; a node whose type is one of ``containers`` is descended into, anything else is a
        leaf (a string, a number, ``None``; with ``containers=(list,)`` a dict too).
    containers : tuple of type
        The node types to descend into (default: dict, list and tuple).
    max_depth : int, optional
        Raise :class:`TooDeep` on meeting a container nested inside ``max_depth`` containers.
    """
    stack: list[tuple[TreePath, Any]] = [((), tree)]
    while stack:
        path, node = stack.pop()
        if not isinstance(node, containers):
            yield path, node
            continue
        if max_depth is not None and len(path) >= max_depth:
            raise TooDeep(f"nested deeper than {max_depth} levels")
        stack.extend((path + (k,), v) for k, v in reversed(_children(node)))


def map_leaves(fn: Callable[[Any], Any], tree: Any) -> Any:
    """The tree of ``fn(leaf)``, same structure (dicts stay dicts, lists and tuples become lists)."""
    if isinstance(tree, dict):
        return {k: map_leaves(fn, v) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [map_leaves(fn, v) for v in tree]
    return fn(tree)


def get(tree: Any, path: TreePath) -> Any:
    """The node of ``tree`` at ``path``."""
    for key in path:
        tree = tree[key]
    return tree


def replace(tree: Any, path: TreePath, value: Any) -> Any:
    """A copy of ``tree`` with the node at ``path`` replaced by ``value`` (the nodes on the way copied)."""
    if not path:
        return value
    out = dict(tree) if isinstance(tree, dict) else list(tree)
    out[path[0]] = replace(tree[path[0]], path[1:], value)
    return out
