"""Read a user's YAML file safely: size cap, UTF-8, no aliases, no duplicate keys, YAML 1.2 floats.

Used for the design specs (:mod:`synthesis.spec`); written in ``models/`` so that the synthesis
and the orchestrator can share it without importing each other. Every failure is a
:class:`YamlError` whose message names the file and what is wrong, never a traceback:

* larger than ``max_bytes`` (default 1 MiB): refused before parsing;
* not UTF-8: the byte offset of the first bad byte;
* anchors/aliases (``&a`` / ``*a``): refused when ``aliases=False`` (the default), which closes
  the "billion laughs" expansion bomb; a spec has no use for them;
* a key written twice in one mapping (PyYAML would silently keep the last one);
* nesting deeper than ``max_depth`` (default 64) levels.

Numbers such as ``1e-4`` and ``1.0e9`` are floats (YAML 1.2; PyYAML's YAML 1.1 resolver reads
them as strings).
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

__all__ = ["YamlError", "Loader", "read_yaml", "MAX_BYTES", "MAX_DEPTH"]

MAX_BYTES = 1 << 20
MAX_DEPTH = 64


class YamlError(ValueError):
    """The file cannot be read as a safe YAML mapping; the message names the file."""


class Loader(yaml.SafeLoader):
    """SafeLoader that also reads YAML 1.2 floats such as ``1e-4`` and ``1.0e9``."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


class _StrictLoader(Loader):
    """:class:`Loader` refusing aliases, duplicate keys and deep nesting (checked while composing)."""

    max_depth = MAX_DEPTH
    allow_aliases = False

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent) and not self.allow_aliases:
            ev = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f"alias '*{ev.anchor}' found: anchors and aliases are not accepted "
                "in this file (write the value out)", ev.start_mark)
        self._depth += 1
        try:
            if self._depth > self.max_depth:
                ev = self.peek_event()
                raise yaml.composer.ComposerError(
                    None, None, f"nesting deeper than {self.max_depth} levels", ev.start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    None, None, "a mapping key must be a scalar", key_node.start_mark) from None
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key '{key}' written twice in the same mapping (first on line "
                    f"{seen[key] + 1})", key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


_StrictLoader.add_constructor("tag:yaml.org,2002:map", _StrictLoader.construct_yaml_map)


def read_yaml(path, max_bytes: int = MAX_BYTES, aliases: bool = False,
              max_depth: int = MAX_DEPTH, with_bytes: bool = False):
    """Parse a YAML file into Python data, refusing hostile input with a clear message.

    Parameters
    ----------
    path : str or Path
    max_bytes : int
        Largest file accepted.
    aliases : bool
        Accept anchors and aliases (shared nodes; never expanded into copies here).
    max_depth : int
        Deepest nesting of mappings and sequences accepted.
    with_bytes : bool
        Also return the bytes that were parsed (to hash exactly what was read).

    Returns
    -------
    object or (object, bytes)
        The parsed document (``None`` for an empty file); with ``with_bytes``, and its bytes.

    Raises
    ------
    YamlError
        With ``"<path>: <what>"`` (unreadable, too large, not UTF-8, YAML syntax with line and
        column, alias, duplicate key, too deep).
    """
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(max_bytes + 1)
    except IsADirectoryError:
        raise YamlError(f"{p}: is a folder, not a file") from None
    except OSError as e:
        raise YamlError(f"{p}: cannot read the file ({e.strerror})") from None
    if len(raw) > max_bytes:
        raise YamlError(f"{p}: larger than {max_bytes} bytes; not read")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise YamlError(f"{p}: not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); "
                        "save the file as UTF-8") from None
    loader_cls = type("_L", (_StrictLoader,), {"allow_aliases": aliases, "max_depth": max_depth})
    loader = loader_cls(text)
    try:
        doc = loader.get_single_data()
        return (doc, raw) if with_bytes else doc
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        loc = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        what = getattr(e, "problem", None) or str(e)
        raise YamlError(f"{p}: YAML error at {loc}: {what}") from None
    except RecursionError:
        raise YamlError(f"{p}: nesting too deep to read") from None
    finally:
        loader.dispose()
