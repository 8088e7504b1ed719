"""Reading the user's text files (blade, campaign, programme, polar) with bounded resources.

Every file a user names is read through :func:`read_text_file`: a regular file (not a device,
FIFO or directory: ``/dev/zero`` would never end), at most ``max_bytes`` long, UTF-8 (a clear
error naming the offset of the first bad byte). YAML goes through :func:`load_yaml`:

* safe (``yaml.SafeLoader``: no tags that construct objects);
* YAML 1.2 floats: ``8e-2`` and ``1e3`` are numbers (PyYAML follows YAML 1.1, where a float needs
  a dot and ``8e-2`` is the string "8e-2");
* aliases are allowed (``&defaults`` … ``*defaults``), but a document whose aliases expand to
  more than ``max_nodes`` nodes is refused before anything walks it (the "billion laughs":
  a few hundred bytes that expand to 10⁹ nodes);
* the line of every node, for errors that name ``file:line: field``.

No content of a file is echoed in an error (a wrong path to ``/etc/passwd`` must not print it).
"""

from __future__ import annotations

import re
import stat
from pathlib import Path
from typing import Any

import yaml

__all__ = ["InputFileError", "MAX_FILE_BYTES", "MAX_LIST_ITEMS", "MAX_TEXT_CHARS", "MAX_YAML_NODES",
           "load_yaml", "read_text_file"]

#: A blade, campaign or programme file, or a polar table, is far smaller than this.
MAX_FILE_BYTES = 4 * 1024 * 1024
#: Nodes a YAML document may expand to (aliases counted each time they are used).
MAX_YAML_NODES = 200_000
#: Characters of one text value in a YAML file (a name, a path, a choice): a campaign name,
#: a file path or a label is far shorter; a longer one is a mistake (or an attack on the logs).
MAX_TEXT_CHARS = 4096
#: Items of one list in a YAML file (programme points, map grid values, calibration targets).
MAX_LIST_ITEMS = 20_000


class InputFileError(ValueError):
    """A user's file cannot be read as text or YAML within the limits; the message says why."""


def read_text_file(path: str | Path, *, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes``."""
    p = Path(path)
    try:
        info = p.stat()
    except OSError as exc:
        raise InputFileError(f"cannot read {p}: {exc.strerror}") from exc
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"{p} is not a regular file")
    if info.st_size > max_bytes:
        raise InputFileError(f"{p} is {info.st_size} bytes; at most {max_bytes} are read")
    try:
        with p.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise InputFileError(f"cannot read {p}: {exc.strerror}") from exc
    if len(data) > max_bytes:
        raise InputFileError(f"{p} is larger than {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{p} is not UTF-8 text (byte {exc.start} is "
                             f"{data[exc.start]:#04x})") from exc


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (``8e-2``); no other change."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def _expanded_size(root: yaml.Node, max_nodes: int) -> int:
    """Nodes of the document with every alias expanded, counted with a memo (each distinct node
    once), so that the count itself costs no more than the document's distinct nodes."""
    memo: dict[int, int] = {}

    def size(node: yaml.Node) -> int:
        key = id(node)
        if key in memo:
            return memo[key]
        memo[key] = 1                      # a recursive alias (&a [*a]) counts once
        total = 1
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                total += size(k) + size(v)
                if total > max_nodes:
                    break
        elif isinstance(node, yaml.SequenceNode):
            for item in node.value:
                total += size(item)
                if total > max_nodes:
                    break
        memo[key] = total
        return total

    return size(root)


def load_yaml(text: str, *, max_nodes: int = MAX_YAML_NODES
              ) -> tuple[Any, dict[tuple, int]]:
    """(data, line map) of a YAML document: ``line map`` takes a path of keys and indices
    (``("points", 2, "dwell")``) to its 1-based line. Raises ``yaml.YAMLError`` for bad YAML
    and :class:`InputFileError` for a document that expands beyond ``max_nodes``."""
    loader = _Loader(text)
    try:
        try:
            root = loader.get_single_node()
        except RecursionError as exc:
            raise InputFileError("the YAML is nested too deeply") from exc
        if root is None:
            return None, {}
        if _expanded_size(root, max_nodes) > max_nodes:
            raise InputFileError(f"the YAML expands to more than {max_nodes} nodes "
                                 "(aliases used over and over); refused")
        _check_sizes(root)
        try:
            data = loader.construct_document(root)
        except RecursionError as exc:
            raise InputFileError("the YAML is nested too deeply") from exc
    finally:
        loader.dispose()
    try:
        return data, _line_map(root)
    except RecursionError as exc:
        raise InputFileError("the YAML is nested too deeply") from exc


def _check_sizes(root: yaml.Node) -> None:
    """No text value longer than :data:`MAX_TEXT_CHARS`, no list longer than
    :data:`MAX_LIST_ITEMS` (the error names the line, not the value)."""
    seen: set[int] = set()
    stack = [root]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        line = node.start_mark.line + 1
        if isinstance(node, yaml.ScalarNode):
            if len(node.value) > MAX_TEXT_CHARS:
                raise InputFileError(f"line {line}: a value of {len(node.value)} characters; "
                                     f"at most {MAX_TEXT_CHARS}")
        elif isinstance(node, yaml.SequenceNode):
            if len(node.value) > MAX_LIST_ITEMS:
                raise InputFileError(f"line {line}: a list of {len(node.value)} items; at most "
                                     f"{MAX_LIST_ITEMS}")
            stack.extend(node.value)
        elif isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                stack.extend((key, value))


def _line_map(root: yaml.Node) -> dict[tuple, int]:
    """Path → line of every node, each distinct node visited once (an alias's path is not
    listed; errors there name the nearest listed parent)."""
    lines: dict[tuple, int] = {}
    seen: set[int] = set()

    def walk(node: yaml.Node, path: tuple) -> None:
        lines.setdefault(path, node.start_mark.line + 1)
        if id(node) in seen:
            return
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                name = key.value if isinstance(key, yaml.ScalarNode) else str(id(key))
                lines[path + (name,)] = key.start_mark.line + 1
                walk(value, path + (name,))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                walk(item, path + (i,))

    walk(root, ())
    return lines
