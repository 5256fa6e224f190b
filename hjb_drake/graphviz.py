"""Drake's Graphviz source of a diagram, made comparable.

- `normalize_graphviz`: the same diagram gives the same text in every
  process (Drake numbers systems by id and orders edges by address).
- `stamped_graphviz` / `rendered_drake_version`: the text carries the Drake
  version that rendered it, on a comment line, since Drake's rendering (and
  its own systems' ports) changes between releases.
- `graphviz_structure`: what a diagram *is*, read back from that text: its
  systems (class and name), the ports of our own systems, the ports of
  Drake's systems that are connected, and every connection by port name. Two
  Drake versions that render the same diagram give the same structure.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hjb_drake.versions import drake_version

# A Drake system id as GetGraphvizString prints it: the node ``s12``, the
# diagram ``_12`` (and its exported ports ``_12_u0``) and the clusters
# ``cluster12diagram`` / ``cluster12subsystems``.
_SYSTEM_ID = re.compile(r"(?<![\w])(s|_|cluster)(\d+)(?=diagram\b|subsystems\b|\W|_)")
_EDGE = re.compile(r"^\S+ -> \S+")

_STAMP = "// rendered with drake "
_STAMP_LINE = re.compile(r"^// rendered with drake (\S+)$", re.MULTILINE)

_NODE_START = re.compile(r"^(s\d+) \[shape=none, border=0, label=<$")
_CLASS = re.compile(r"^<B>(.*)</B><BR/>$")
_NAME = re.compile(r"^name=(.*)$")
_PORT = re.compile(r'<TD PORT="([uy])(\d+)"[^>]*>(.*?)</TD>')
_TAG = re.compile(r"<[^>]+>")
_CONNECTION = re.compile(r"^(s\d+):y(\d+):e -> (s\d+):u(\d+):w$")

# The classes of our own systems are printed with their module path.
OWN_CLASS_PREFIX = "hjb_drake."


def normalize_graphviz(dot: str) -> str:
    """Returns Drake's Graphviz source with the system ids renumbered 0, 1,
    ... in order of first appearance and the edges of each block sorted
    (Drake orders them by memory address), so that the same diagram gives
    the same text in every process."""
    numbers: dict[str, int] = {}

    def renumber(match: re.Match) -> str:
        number = numbers.setdefault(match[2], len(numbers))
        return f"{match[1]}{number}"

    lines = _SYSTEM_ID.sub(renumber, dot).splitlines()
    result, edges = [], []
    for line in lines + [""]:
        if _EDGE.match(line):
            edges.append(line)
            continue
        result.extend(sorted(edges))
        edges = []
        result.append(line)
    return "\n".join(result[:-1]).rstrip("\n") + "\n"


def stamped_graphviz(dot: str) -> str:
    """`normalize_graphviz` of `dot`, after a comment line naming the Drake
    version that rendered it (Graphviz reads ``//`` lines as comments)."""
    return f"{_STAMP}{drake_version()}\n{normalize_graphviz(dot)}"


def rendered_drake_version(text: str) -> str | None:
    """The Drake version a stamped rendering names, or None."""
    match = _STAMP_LINE.search(text)
    return match[1] if match else None


@dataclass(frozen=True)
class GraphvizStructure:
    """A diagram's systems, ports and connections, by name."""

    # (class, name) of every system.
    systems: frozenset[tuple[str, str]]
    # (system name, "input" | "output", port name): every port of our own
    # systems; of Drake's, the connected ones.
    ports: frozenset[tuple[str, str, str]]
    # (source system, output port, destination system, input port).
    connections: frozenset[tuple[str, str, str, str]]

    def differences(self, other: GraphvizStructure) -> list[str]:
        """What `other` has that this lacks (``+``) and the reverse (``-``),
        one line each, sorted."""
        lines = []
        for field in ("systems", "ports", "connections"):
            mine, theirs = getattr(self, field), getattr(other, field)
            lines += [f"+ {field[:-1]} {item}" for item in sorted(theirs - mine)]
            lines += [f"- {field[:-1]} {item}" for item in sorted(mine - theirs)]
        return lines


def graphviz_structure(dot: str) -> GraphvizStructure:
    """Reads the structure of a diagram from its (raw, normalized or stamped)
    Graphviz source, nested diagrams' insides excluded (as rendered)."""
    nodes: dict[str, tuple[str, str]] = {}
    node_ports: dict[str, dict[tuple[str, int], str]] = {}
    current = None
    connections_raw = []
    for line in dot.splitlines():
        if match := _NODE_START.match(line):
            current = match[1]
            node_ports[current] = {}
            nodes[current] = ("", "")
        elif match := _CONNECTION.match(line):
            connections_raw.append((match[1], int(match[2]), match[3], int(match[4])))
        elif current is not None:
            if match := _CLASS.match(line):
                nodes[current] = (match[1], nodes[current][1])
            elif match := _NAME.match(line):
                nodes[current] = (nodes[current][0], match[1])
            else:
                for kind, index, label in _PORT.findall(line):
                    text = _TAG.sub("", label).strip()
                    if text:
                        node_ports[current][(kind, int(index))] = text
            if line == ">];":
                current = None

    def port(node: str, kind: str, index: int) -> str:
        return node_ports[node].get((kind, index), f"{kind}{index}")

    connections = set()
    ports = set()
    for src, out_index, dst, in_index in connections_raw:
        src_name, dst_name = nodes[src][1], nodes[dst][1]
        out_port, in_port = port(src, "y", out_index), port(dst, "u", in_index)
        connections.add((src_name, out_port, dst_name, in_port))
        ports.add((src_name, "output", out_port))
        ports.add((dst_name, "input", in_port))
    for node, (cls, name) in nodes.items():
        if cls.startswith(OWN_CLASS_PREFIX):
            for (kind, _), label in node_ports[node].items():
                ports.add((name, "input" if kind == "u" else "output", label))
    return GraphvizStructure(
        systems=frozenset(nodes.values()),
        ports=frozenset(ports),
        connections=frozenset(connections),
    )
