"""The one reader of the TOML and YAML documents fara-drake reads (scenarios, presets, sweep,
tuning and calibration specs, calibrated models): `read_table_file` for a file,
`parse_toml` for text. Both bound what they read before it is parsed into data:

- `MAX_BYTES`: far beyond any spec written by hand or by a script (a sweep axis of a
  million values is about 7 MB), and small enough to parse in seconds.
- YAML: aliases make a document of 1 KB stand for a structure of billions of nodes (an
  "alias bomb"); once expanded, any message that shows a value can be gigabytes long. The
  document is composed (PyYAML's composer, which shares an aliased node instead of copying
  it) and its nodes are counted as they would be expanded, with their nesting depth,
  before Drake's loader builds any data. More than `MAX_NODES`, deeper than `MAX_DEPTH`,
  or aliases that make it more than `MAX_ALIAS_GROWTH` times the document's own nodes
  (and above 10 000) is refused.
- YAML: a key given twice in one mapping, at any depth, is refused naming it and both its
  lines (a YAML loader keeps the last value silently; TOML refuses it too).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..errors import ScenarioError

MAX_BYTES = 32 * 1024 * 1024
MAX_NODES = 1_000_000
MAX_DEPTH = 100
MAX_ALIAS_GROWTH = 10


def check_size(raw: bytes, path, error) -> None:
    """Raises `error` for a document above MAX_BYTES."""
    if len(raw) > MAX_BYTES:
        raise error(
            f"{path}: {len(raw) / 1e6:.3g} MB; a scenario or spec file may have at "
            f"most {MAX_BYTES / 1e6:.3g} MB"
        )


def check_yaml(text: str, path, error) -> None:
    """Raises `error` for a YAML document whose expansion has more than MAX_NODES nodes or
    is nested deeper than MAX_DEPTH (module docstring). Syntax errors are left to the
    loader that follows, which names them."""
    import yaml

    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return
    except RecursionError:
        raise error(f"{path}: nested deeper than {MAX_DEPTH} levels") from None
    if root is None:
        return
    seen = {}
    nodes, depth = _expanded(root, seen)
    if depth > MAX_DEPTH:
        raise error(f"{path}: nested {depth} levels deep; at most {MAX_DEPTH} are read")
    if nodes > max(MAX_ALIAS_GROWTH * len(seen), 10_000):
        raise error(
            f"{path}: its aliases expand its {len(seen)} values to {_count(nodes)}; "
            f"at most {MAX_ALIAS_GROWTH} times the document's own are read (a YAML "
            f"alias bomb?)"
        )
    if nodes > MAX_NODES:
        raise error(
            f"{path}: its aliases expand to {_count(nodes)} values; at most "
            f"{MAX_NODES:g} are read (a YAML alias bomb?)"
        )
    _check_unique_keys(root, path, error)


def _check_unique_keys(root, path, error) -> None:
    """Raises `error` for a mapping that gives a key twice; each node is visited once (an
    aliased one is shared), without recursion."""
    import yaml

    stack, visited = [root], set()
    while stack:
        node = stack.pop()
        if id(node) in visited or not isinstance(node.value, list):
            continue
        visited.add(id(node))
        first = {}
        for item in node.value:
            if isinstance(node, yaml.MappingNode) and isinstance(item[0], yaml.ScalarNode):
                key, line = item[0].value, item[0].start_mark.line + 1
                if key in first:
                    raise error(
                        f"{path}: line {line}: key {key!r} is given twice (first on line "
                        f"{first[key]}); give each key once"
                    )
                first[key] = line
            stack.extend(item if isinstance(item, tuple) else (item,))


def _expanded(node, seen: dict) -> tuple[int, int]:
    """(nodes, depth) of `node` once every alias is copied; `seen` memoises shared nodes,
    so a bomb is measured without being expanded. Stops counting past the bounds."""
    key = id(node)
    if key in seen:
        return seen[key]
    seen[key] = (MAX_NODES + 1, MAX_DEPTH + 1)  # a node inside itself: refused
    nodes, depth = 1, 1
    children = []
    if isinstance(node.value, list):
        for item in node.value:
            children.extend(item if isinstance(item, tuple) else (item,))
    for child in children:
        n, d = _expanded(child, seen)
        nodes, depth = nodes + n, max(depth, d + 1)
        if nodes > MAX_NODES or depth > MAX_DEPTH:
            break
    seen[key] = (nodes, depth)
    return nodes, depth


def _count(n: int) -> str:
    return f"more than {MAX_NODES:g}" if n > MAX_NODES else f"{n:g}"


def read_table_file(path: Path, error=ScenarioError) -> dict:
    """A TOML file (or YAML, through Drake's own loader) as plain data; a file that cannot
    be read or parsed raises `error` naming it."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise error(f"{path}: cannot be read ({err.strerror})") from None
    check_size(raw, path, error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file (not UTF-8)") from None
    if path.suffix in (".yaml", ".yml"):
        data = _parse_yaml(text, path, error)
    else:
        data = parse_toml(text, path, error)
    if not isinstance(data, dict):
        raise error(f"{path}: expected a table of fields at the top level")
    return data


def parse_toml(text: str, where, error=ScenarioError) -> dict:
    """TOML text as plain data; a document that does not parse raises `error` naming
    `where` (a file, or what the text is: "--set value")."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(f"{where}: not valid TOML ({err})") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise error(f"{where}: not valid TOML here (nested too deeply to read)") from None
    except ValueError as err:  # an integer past Python's digit limit, say
        raise error(f"{where}: not valid TOML here ({str(err).split(':')[0][:120]})") from None


def _parse_yaml(text: str, path, error):
    from pydrake.common.yaml import yaml_load_data

    check_yaml(text, path, error)
    try:
        return yaml_load_data(text)
    except Exception as err:  # Drake's YAML errors are RuntimeError or yaml's own
        raise error(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
