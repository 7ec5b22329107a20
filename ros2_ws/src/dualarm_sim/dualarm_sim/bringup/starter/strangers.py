"""Who belongs to the run: nodes on the cell's domain and namespace the starter did not start.

The wheels' Fast DDS has no DDS-Security: anything on the domain may publish the cell's
topics or call /sim/start. Every topic of the loop has one publisher in a cell
(``health.ONE_PUBLISHER``); a second one (a stray plant started by hand, a controller left
running, a replay) would feed the nodes states or commands of another cell. The starter
looks before /sim/start, once every node's data path is up (its monitor has been on the
domain since before the nodes started, so it has discovered whoever was there), and while
the run steps (:class:`StrangerWatch`); the nodes themselves refuse a topic with two
publishers (health.NodeHealth.count_publishers), the plant stopping the arms.
"""

from __future__ import annotations

import time

from dualarm_control.nodes.health import (
    ONE_PUBLISHER,
    UNNAMED,
    endpoint_node,
    strangers_among,
)

WATCH_PERIOD = 0.5     # [s] wall time between two looks while the run steps
NAMING_TIME = 3.0      # [s] the longest a finding waits for its publishers' names


def strangers(node, cell_nodes: set[str]) -> list[str]:
    """Return one line per node publishing a loop topic that is not the cell's own.

    ``node``: a node in the cell's namespace (the starter's monitor); ``cell_nodes``: the
    names of the nodes the starter started there. A node of the cell's name that is a
    second of that name, or of another name, publishing a loop topic, is a stranger; one that
    only listens (a viewer, rviz) is not.
    """
    namespace = node.get_namespace().rstrip('/')
    lines = []
    for name, count in sorted(_names(node, namespace).items()):
        if name in cell_nodes and count > 1:
            lines.append(f'{count} nodes named {namespace}/{name} (the starter started one)')
    for topic in sorted(ONE_PUBLISHER):
        resolved = f'{namespace}/{topic}'
        publishers = sorted(endpoint_node(info)
                            for info in node.get_publishers_info_by_topic(resolved))
        if len(publishers) > 1 or strangers_among(publishers, ONE_PUBLISHER[topic]):
            lines.append(f'publishers of {resolved}, where the cell has one: '
                         f"{', '.join(publishers)}")
    return lines


def _names(node, namespace: str) -> dict[str, int]:
    """Return how many nodes of each name the graph has in ``namespace``."""
    counts: dict[str, int] = {}
    for name, node_namespace in node.get_node_names_and_namespaces():
        if node_namespace.rstrip('/') == namespace:
            counts[name] = counts.get(name, 0) + 1
    return counts


def contested_lines(plant_status: dict) -> list[str]:
    """Return the plant's inputs with more publishers than the cell's one, as lines.

    The plant, whose commands they are, may see a stranger before the starter does: its
    /sim/status says ``contested`` (topic: publishers).
    """
    return [f"publishers of {topic}, where the cell has one: {', '.join(publishers)}"
            for topic, publishers in sorted(plant_status.get('contested', {}).items())]


def refusal(lines: list[str], domain_id: int, namespace: str) -> str:
    """Return the starter's refusal of a run whose domain holds ``lines``' strangers."""
    return (f'nodes the starter did not start are on ROS_DOMAIN_ID {domain_id} in '
            f"{namespace}: {'; '.join(lines)}. Stop them, or run on another --domain-id or "
            '--namespace (--allow-others: start anyway; the nodes still refuse a topic with '
            'two publishers). A node SIGKILLed in the last 20 s may still be listed: DDS '
            'forgets it when its lease ends')


class StrangerWatch:
    """Look for strangers every WATCH_PERIOD while the run steps; the first found stays.

    A finding counts when two looks in a row make it and every publisher in it has its name
    (discovery tells an endpoint before its node's name: health.UNNAMED), or after PATIENCE
    looks in a row: one look can catch a graph half discovered. The plant's word counts at
    once (it stopped the arms for it); :meth:`named` then waits a little for the names.
    """

    PATIENCE = 4

    def __init__(self, node, cell_nodes: set[str], plant_status=lambda: {}) -> None:
        """``plant_status``: the plant's newest /sim/status, whose ``contested`` counts at once."""
        self._node = node
        self._plant_status = plant_status
        self._cell_nodes = cell_nodes
        self._next = 0.0
        self._seen = 0            # looks in a row that found strangers
        self.found: list[str] = []

    def named(self, spin, patience: float = NAMING_TIME) -> list[str]:
        """Return what was found, with its publishers' names where discovery gives them.

        ``spin()``: let the node's graph move on (the monitor's spin) while waiting up to
        ``patience`` seconds for a look whose every publisher has its name.
        """
        deadline = time.monotonic() + patience
        while any(UNNAMED in line for line in self.found) and time.monotonic() < deadline:
            spin()
            lines = strangers(self._node, self._cell_nodes)
            if lines and not any(UNNAMED in line for line in lines):
                self.found = lines
        return self.found

    def confirm(self, spin) -> list[str]:
        """Look now; return a finding once two looks WATCH_PERIOD apart make it (named).

        ``spin()``: let the node's graph move on meanwhile (the monitor's spin).
        """
        self._next = 0.0
        while not self.look() and self._seen:
            deadline = time.monotonic() + WATCH_PERIOD
            while time.monotonic() < deadline:
                spin()
        return self.named(spin) if self.found else []

    def settled(self) -> bool:
        """Whether the last look found nobody, or a finding counts (:meth:`look` first)."""
        return bool(self.found) or self._seen == 0

    def look(self) -> list[str]:
        """Return the strangers found (looking again once WATCH_PERIOD has passed)."""
        now = time.monotonic()
        if not self.found:
            self.found = contested_lines(self._plant_status())
        if not self.found and now >= self._next:
            self._next = now + WATCH_PERIOD
            lines = strangers(self._node, self._cell_nodes)
            self._seen = self._seen + 1 if lines else 0
            named = not any(UNNAMED in line for line in lines)
            if self._seen >= self.PATIENCE or self._seen >= 2 and named:
                self.found = lines
        return self.found
