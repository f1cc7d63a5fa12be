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
them as strings), and date-like scalars (``2024-01-01``) stay text (YAML 1.2 has no timestamps).

The scenario loader (:mod:`orchestrator.yamlfile`) reads its files with the same first step
(:func:`read_text`), the same implicit resolvers (:class:`Loader`) and the same syntax-error
message (:func:`syntax_error`); it accepts aliases (with a limit on their expansion) and
reports every problem instead of the first.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

__all__ = ["YamlError", "Loader", "read_yaml", "read_text", "syntax_error", "line_col",
           "MAX_BYTES", "MAX_DEPTH"]

MAX_BYTES = 1 << 20
MAX_DEPTH = 64


class YamlError(ValueError):
    """The file cannot be read as a safe YAML mapping: ``"<path>: <what>"``.

    Attributes
    ----------
    path : str
        The file as given.
    what : str
        What is wrong, without the file name.
    strerror : str or None
        The system's reason when the file could not be read at all ("No such file or
        directory"), else None.
    """

    def __init__(self, path, what: str, strerror: str | None = None):
        self.path, self.what, self.strerror = str(path), what, strerror
        super().__init__(f"{path}: {what}")


_TS = "tag:yaml.org,2002:timestamp"


class Loader(yaml.SafeLoader):
    """SafeLoader reading YAML 1.2 floats such as ``1e-4`` and ``1.0e9``, and date-like
    scalars as text."""


Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != _TS]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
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


def line_col(data: bytes, pos: int) -> str:
    """``"line L, column C"`` (1-based) of byte offset ``pos`` in ``data``."""
    line = data.count(b"\n", 0, pos) + 1
    col = pos - (data.rfind(b"\n", 0, pos) + 1) + 1
    return f"line {line}, column {col}"


def read_text(path, max_bytes: int = MAX_BYTES, limit_of: str = "this kind of file"):
    """The text of a user's file: at most ``max_bytes`` bytes, UTF-8.

    Parameters
    ----------
    path : str or Path
    max_bytes : int
        Largest file accepted (read no further than one byte past it).
    limit_of : str
        What the limit is for, in the message (``"a scenario file"``).

    Returns
    -------
    (str, bytes)
        The text and the bytes it was decoded from.

    Raises
    ------
    YamlError
        Unreadable, a folder, too large, or not UTF-8 (the first bad byte by line and column).
    """
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(max_bytes + 1)
    except IsADirectoryError:
        raise YamlError(p, "is a folder, not a file") from None
    except OSError as e:
        raise YamlError(p, f"cannot read the file ({e.strerror})", e.strerror) from None
    if len(raw) > max_bytes:
        raise YamlError(p, f"the file is larger than {max_bytes:,} bytes, the limit for "
                        f"{limit_of}; not read")
    try:
        return raw.decode("utf-8"), raw
    except UnicodeDecodeError as e:
        raise YamlError(p, f"not UTF-8 text: byte 0x{raw[e.start]:02x} at "
                        f"{line_col(raw, e.start)} (save the file as UTF-8)") from None


def syntax_error(e: yaml.YAMLError, text: str) -> str:
    """``"YAML syntax error at line L, column C: <problem>"`` for a parser error on ``text``."""
    mark = getattr(e, "problem_mark", None)
    if mark is None and isinstance(e, yaml.reader.ReaderError):
        loc = line_col(text.encode("utf-8", "replace"),
                       len(text[:e.position].encode("utf-8", "replace")))
        c = e.character if isinstance(e.character, int) else ord(str(e.character)[:1] or "?")
        what = f"character U+{c:04X} is not allowed in YAML"
    else:
        loc = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        what = getattr(e, "problem", None) or str(e)
    return f"YAML syntax error at {loc}: {what}"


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
    text, raw = read_text(p, max_bytes, "this file")
    loader_cls = type("_L", (_StrictLoader,), {"allow_aliases": aliases, "max_depth": max_depth})
    loader = loader_cls(text)
    try:
        doc = loader.get_single_data()
        return (doc, raw) if with_bytes else doc
    except yaml.YAMLError as e:
        raise YamlError(p, syntax_error(e, text)) from None
    except RecursionError:
        raise YamlError(p, "nesting too deep to read") from None
    finally:
        loader.dispose()
