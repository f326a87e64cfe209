"""Cross-references to a public object under another of its paths link to where it is
documented.

The API pages document each object once, under its shortest public path
(``statrl_drake.drake.make_gym_env``), while docstrings often name it where it is defined
(``statrl_drake.drake.gym.make_gym_env``) or where a sibling module re-exports it. Sphinx
resolves neither by itself and renders such a reference as plain code. Here a reference
to a ``statrl_drake`` name that Sphinx cannot find is imported, and if it is the same
object as a documented one (a class, function or registry; a method or attribute as the
same member of the same class), the reference links to that entry.
"""

from __future__ import annotations

import importlib
import inspect

from sphinx.util import logging

logger = logging.getLogger(__name__)

PACKAGE = "statrl_drake"
_UNSHARED = (int, float, complex, str, bytes, bool, tuple, frozenset, type(None))


def resolve(dotted: str) -> tuple[object, object]:
    """``(owner, obj)``: the object ``dotted`` names and the object it is an attribute of
    (None for a module). An attribute of the longest importable module prefix before the
    last part comes first, else the module itself (a function may share its name with the
    module defining it: ``statrl_drake.search.pgpe``). ``ImportError`` if nothing resolves."""
    parts = dotted.split(".")
    for k in [*range(len(parts) - 1, 0, -1), len(parts)]:
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        owner = None
        try:
            for attribute in parts[k:]:
                owner, obj = obj, getattr(obj, attribute)
        except AttributeError:
            continue
        return owner, obj
    raise ImportError(dotted)


def _key(dotted: str):
    """A key for the object ``dotted`` names: ``("member", id(class), name)`` for a member of
    a class, ``("object", id(obj))`` for a class, function or mutable registry, else None."""
    try:
        owner, obj = resolve(dotted)
    except ImportError:
        return None
    if inspect.isclass(owner):
        return ("member", id(owner), dotted.split(".")[-1])
    if isinstance(obj, _UNSHARED) or inspect.ismodule(obj):
        return None  # equal values are not the same entry; modules resolve by name
    return ("object", id(obj))


_CACHE: dict = {}  # key -> documented name, built once every page has been read
_UNRESOLVED: set[str] = set()


def _documented(env) -> dict:
    if not _CACHE:
        for name in env.get_domain("py").objects:
            if name.startswith(PACKAGE + "."):
                key = _key(name)
                if key is not None:
                    _CACHE.setdefault(key, name)
    return _CACHE


def _missing_reference(app, env, node, contnode):
    target = node.get("reftarget", "")
    if node.get("refdomain") != "py" or not target.startswith(PACKAGE + "."):
        return None
    key = _key(target)
    name = _documented(env).get(key) if key is not None else None
    if name is None or name == target:
        _UNRESOLVED.add(f"{node['refdoc']}: {target}")
        return None
    domain = env.get_domain("py")
    return domain.resolve_xref(env, node["refdoc"], app.builder, "obj", name, node, contnode)


def _env_updated(app, env):
    _CACHE.clear()  # the objects are known only once every page is read


def _build_finished(app, exception):
    if _UNRESOLVED:  # private or undocumented names: plain code in the page, said here
        logger.info(
            "references to statrl_drake names with no entry (%d): %s",
            len(_UNRESOLVED),
            "; ".join(sorted(" ".join(u.split()) for u in _UNRESOLVED)),
        )


def setup(app):
    app.connect("env-updated", _env_updated)
    app.connect("build-finished", _build_finished)
    app.connect("missing-reference", _missing_reference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
