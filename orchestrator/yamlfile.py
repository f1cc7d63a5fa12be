"""Read one YAML file as hostile input: every way it can be bad becomes a Problem, never a crash.

A scenario file (or a base it ``extends``) is read in three steps (``docs/scenario-format.md``,
*Hostile input*):

1. the bytes: at most :data:`MAX_BYTES`, and UTF-8 text (a Latin-1 ``é`` is reported with its
   line and column, not as ``UnicodeDecodeError``);
2. the YAML events, before anything is built from them (the parser keeps an explicit state
   stack, so this pass cannot overflow the Python stack): nesting deeper than
   :data:`MAX_DEPTH`, more than :data:`MAX_NODES` values once aliases are expanded (an
   alias "billion laughs" bomb is a few hundred bytes), a key written twice in one mapping
   (YAML would silently keep the last; reported with both lines), integers outside the 64-bit
   range (which no FMI type holds, and which Python would spend unbounded time converting),
   scalars whose explicit tag (``!!int``, ``!!float``...) does not fit their text;
3. the document, built with a safe loader that reads YAML 1.2 floats (``1e-4``) and keeps
   date-like scalars as text (YAML 1.2 has no timestamps).

Each problem names the file, the key path (``experiment.stop``) and the line.
"""
from __future__ import annotations

import yaml

from models.yamlsafe import Loader as _SpecLoader
from models.yamlsafe import YamlError, read_text, syntax_error

from .errors import Problem

#: A scenario file larger than this is refused before it is parsed (bytes).
MAX_BYTES = 4 * 2**20
#: Deepest nesting of mappings and lists (a scenario needs about 7).
MAX_DEPTH = 64
#: Most values (scalars, mappings, lists) in one file after expanding aliases.
MAX_NODES = 1_000_000
#: Integers must fit a signed 64-bit integer (FMI 2.0 Integer is 32 bits; the plan checks that).
INT_MAX = 2**63 - 1

_INT = "tag:yaml.org,2002:int"


# libyaml's parser when PyYAML was built with it: the pure-Python scanner looks up to 1024
# characters ahead in flow context at a cost per open bracket (about 1 s for a line of "[").
_Safe = yaml.CSafeLoader if getattr(yaml, "__with_libyaml__", False) else yaml.SafeLoader


class Loader(_Safe):
    """Safe loader reading YAML 1.2 floats such as ``1e-4`` and ``1.0e9``, and date-like
    scalars (``2024-01-01``) as text: the implicit resolvers of :class:`models.yamlsafe.Loader`
    (the design specs')."""


Loader.yaml_implicit_resolvers = {k: list(v) for k, v in _SpecLoader.yaml_implicit_resolvers.items()}


def _short(text: str, n: int = 40) -> str:
    if len(text) <= n:
        return text
    return f"{text[:n // 2]}...{text[-n // 2:]} ({len(text)} characters)"


class _Frame:
    __slots__ = ("kind", "path", "anchor", "size", "key", "expect_key", "index", "keys",
                 "is_key")

    def __init__(self, kind, path, anchor, is_key):
        self.kind, self.path, self.anchor, self.is_key = kind, path, anchor, is_key
        self.size = 1                # values in this subtree, aliases expanded
        self.key = None
        self.expect_key = kind == "map"
        self.index = 0
        self.keys: dict = {}


class _Stop(Exception):
    """A limit was hit: the rest of the file is not looked at."""


def _scan(text: str, shown: str, problems: list) -> None:
    """The event pass of step 2; append problems (stops at the first exceeded limit)."""
    try:
        loader = Loader(text)
    except yaml.YAMLError:
        return    # reported with its position by step 3
    stack: list = []
    anchors: dict = {}
    total = 0

    def add(msg, path, mark):
        problems.append(Problem(shown, path, f"{msg} (line {mark.line + 1})"))

    def child_path(fr):
        """Key path of the value that starts now inside frame ``fr``."""
        if fr is None:
            return ""
        if fr.kind == "seq":
            fr.index += 1
            return f"{fr.path}[{fr.index - 1}]"
        return f"{fr.path}.{fr.key}" if fr.path else str(fr.key)

    def value_done(fr, size, path):
        nonlocal total
        total += size
        if total > MAX_NODES:
            raise _Stop(path, f"the file expands to more than {MAX_NODES:,} values (each alias "
                        "repeats everything its anchor holds); a scenario needs far fewer")
        if fr is not None:
            fr.size += size
            fr.expect_key = fr.kind == "map"

    def key_seen(fr, ev):
        """A scalar key of mapping ``fr``: remember it, report a duplicate."""
        try:
            key = ev.value
            if len(ev.value) < 64:
                key = loader.construct_object(yaml.ScalarNode(
                    _tag(loader, ev), ev.value, ev.start_mark, ev.end_mark, style=ev.style))
                hash(key)
        except Exception:  # noqa: BLE001 - a key that cannot be built is reported by step 3
            key = ev.value
        fr.key = ev.value
        fr.expect_key = False
        if "\x00" in ev.value:
            add(f"key {_short(ev.value)!r} contains a NUL character (\\0)",
                f"{fr.path}.?" if fr.path else "?", ev.start_mark)
        first = fr.keys.get(key)
        if first is not None and key != "<<":
            add(f"duplicate key '{_short(ev.value)}' (first at line {first}); YAML would "
                "silently keep only the last one: write each key once",
                f"{fr.path}.{ev.value}" if fr.path else ev.value, ev.start_mark)
        else:
            fr.keys[key] = ev.start_mark.line + 1

    try:
        while loader.check_event():
            ev = loader.get_event()
            fr = stack[-1] if stack else None
            at_key = fr is not None and fr.expect_key
            if isinstance(ev, yaml.ScalarEvent):
                if at_key:
                    key_seen(fr, ev)
                    continue
                path = child_path(fr)
                _check_scalar(loader, ev, path, add)
                if ev.anchor:
                    anchors[ev.anchor] = 1
                value_done(fr, 1, path)
            elif isinstance(ev, yaml.AliasEvent):
                if at_key:              # an alias as a key: left to step 3
                    fr.key, fr.expect_key = "*" + ev.anchor, False
                    continue
                path = child_path(fr)
                value_done(fr, anchors.get(ev.anchor, 1), path)
            elif isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                if at_key:              # a complex key (a list or mapping as a key)
                    path = f"{fr.path}.?" if fr.path else "?"
                else:
                    path = child_path(fr)
                if len(stack) >= MAX_DEPTH:
                    raise _Stop(stack[1].path if len(stack) > 1 else path,
                                f"nested more than {MAX_DEPTH} levels deep (line "
                                f"{ev.start_mark.line + 1}); a scenario needs fewer than 10")
                stack.append(_Frame("map" if isinstance(ev, yaml.MappingStartEvent) else "seq",
                                    path, ev.anchor, at_key))
            elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                done = stack.pop()
                if done.anchor:
                    anchors[done.anchor] = done.size
                parent = stack[-1] if stack else None
                if done.is_key:
                    parent.key, parent.expect_key = "?", False
                    continue
                # the subtree's values were counted as they came; count the node itself
                value_done(parent, 1, done.path)
                if parent is not None:
                    parent.size += done.size - 1
    except _Stop as e:
        problems.append(Problem(shown, e.args[0], e.args[1]))
    except yaml.YAMLError:
        pass   # reported with its position by step 3
    finally:
        loader.dispose()


def _tag(loader, ev) -> str:
    if ev.tag is not None and ev.tag != "!":
        return ev.tag
    return loader.resolve(yaml.ScalarNode, ev.value, ev.implicit)


def _check_scalar(loader, ev, path, add) -> None:
    """NUL characters; integers outside the 64-bit range; tagged scalars that cannot be built."""
    if "\x00" in ev.value:     # only an escape ("\0") can write one: no name or path has it
        add(f"{_short(ev.value)!r} contains a NUL character (\\0)", path, ev.start_mark)
        return
    tag = _tag(loader, ev)
    if tag == _INT:
        digits = ev.value.lstrip("+-").replace("_", "")
        if len(digits) > 80:        # 0b + 64 binary digits is the longest in range
            add(f"integer {_short(ev.value)} is too large: integers must lie within "
                f"+-{INT_MAX} (64 bits)", path, ev.start_mark)
            return
    if tag == _INT or ev.tag not in (None, "!"):
        try:
            v = loader.construct_object(yaml.ScalarNode(tag, ev.value, ev.start_mark,
                                                        ev.end_mark, style=ev.style))
        except Exception as e:  # noqa: BLE001 - any construction failure is this scalar's fault
            why = getattr(e, "problem", None) or str(e)
            add(f"{_short(ev.value)!r} cannot be read as {tag.rsplit(':', 1)[-1]} ({why})", path,
                ev.start_mark)
            return
        if isinstance(v, int) and not isinstance(v, bool) and abs(v) > INT_MAX:
            add(f"integer {_short(ev.value)} is too large: integers must lie within "
                f"+-{INT_MAX} (64 bits)", path, ev.start_mark)


def read(path, shown: str, problems: list):
    """Read one YAML file; return its top-level mapping, or None after appending problems.

    Parameters
    ----------
    path : Path
        The file.
    shown : str
        The file name as messages show it.
    problems : list of Problem
        Appended to.

    Returns
    -------
    dict or None
    """
    try:
        text, _ = read_text(path, MAX_BYTES, "a scenario file")
    except YamlError as e:
        problems.append(Problem(shown, "", e.what))
        return None
    n = len(problems)
    _scan(text, shown, problems)
    if len(problems) > n:
        return None
    try:
        doc = yaml.load(text, Loader=Loader)  # noqa: S506 - safe loader subclass
    except yaml.YAMLError as e:
        problems.append(Problem(shown, "", syntax_error(e, text)))
        return None
    except (ValueError, TypeError, OverflowError, RecursionError) as e:   # defensive
        problems.append(Problem(shown, "", f"cannot read the YAML ({type(e).__name__}: {e})"))
        return None
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        problems.append(Problem(shown, "", f"the top level must be a mapping, got "
                                f"{type(doc).__name__}"))
        return None
    return doc
