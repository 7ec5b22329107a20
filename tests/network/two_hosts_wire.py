"""The two-hosts test's cable: a layer-2 forwarder with delay and loss, in userspace.

``python two_hosts_wire.py PORT_A PORT_B [SEED]`` runs in a namespace of its own that holds
one end of each host's veth pair: every Ethernet frame that comes in on one port goes out on
the other after ``delay`` seconds, unless it is lost (probability ``loss``, per frame and
direction, from a seeded generator). It stands in for ``tc qdisc ... netem delay D loss P``,
which this machine's kernel does not have (no sch_netem); multicast, ARP and IP fragments
pass like any frame. Frames keep their order (a fixed delay per direction).

Commands on standard input, one a line; each is answered on standard output:

- ``a2b|b2a|both DELAY LOSS``: set a direction's delay [s] and loss [0-1] (``loss`` 1: the
  cable is pulled, and what was in flight is lost too); answered ``ok STATS``;
- ``stats``: answered ``stats STATS``,

STATS being ``{"a2b": {...}, "b2a": {...}}``: frames passed, lost, bytes, send errors so
far.

It ends at the end of its input.
"""

from __future__ import annotations

import collections
import json
import random
import select
import socket
import struct
import sys
import time

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4          # sll_pkttype of a frame this host sent itself
DIRECTIONS = ('a2b', 'b2a')


def open_port(name: str) -> socket.socket:
    """Return a raw socket that takes and sends every frame of interface ``name``."""
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    sock.bind((name, 0))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
    sock.setblocking(False)
    return sock


def clear_udp_checksum(frame: bytearray) -> None:
    """Zero the UDP checksum of an unfragmented IPv4 datagram (IPv4: zero means none).

    A veth hands a raw socket the frame as its sender's stack left it, the UDP checksum
    still to be filled in by an offload that never comes; the receiver would drop it.
    """
    if len(frame) < 42 or frame[12:14] != b'\x08\x00' or frame[23] != 17:
        return
    if struct.unpack_from('!H', frame, 20)[0] & 0x3FFF:     # a fragment: leave it
        return
    offset = 14 + (frame[14] & 0x0F) * 4 + 6
    frame[offset:offset + 2] = b'\x00\x00'


def main() -> None:
    """Forward frames both ways until standard input ends."""
    ports = [open_port(sys.argv[1]), open_port(sys.argv[2])]
    rng = random.Random(int(sys.argv[3]) if len(sys.argv) > 3 else 0)
    settings = [[0.0, 0.0], [0.0, 0.0]]          # per direction: delay [s], loss [1]
    in_flight: list[collections.deque] = [collections.deque(), collections.deque()]
    stats = [{'frames': 0, 'lost': 0, 'bytes': 0, 'send_errors': 0} for _ in DIRECTIONS]
    commands = sys.stdin.buffer

    def answer(line: str) -> None:
        sys.stdout.write(line + '\n')
        sys.stdout.flush()

    answer('ready')
    while True:
        now = time.monotonic()
        for d, frames in enumerate(in_flight):
            while frames and frames[0][0] <= now:
                try:
                    ports[1 - d].send(frames.popleft()[1])
                except OSError:
                    stats[d]['send_errors'] += 1
        due = [frames[0][0] for frames in in_flight if frames]
        timeout = max(0.0, min(due) - time.monotonic()) if due else 0.5
        readable, _, _ = select.select([*ports, commands], [], [], timeout)
        if commands in readable:
            words = commands.readline().decode().split()
            if not words:
                return
            if words[0] != 'stats':
                which = {'a2b': (0,), 'b2a': (1,), 'both': (0, 1)}[words[0]]
                for d in which:
                    settings[d] = [float(words[1]), float(words[2])]
                    if settings[d][1] >= 1.0:
                        stats[d]['lost'] += len(in_flight[d])
                        in_flight[d].clear()
            answer(('stats ' if words[0] == 'stats' else 'ok ')
                   + json.dumps(dict(zip(DIRECTIONS, stats, strict=True))))
        for d, port in enumerate(ports):
            if port not in readable:
                continue
            delay, loss = settings[d]
            while True:
                try:
                    frame, address = port.recvfrom(65536)
                except BlockingIOError:
                    break
                except OSError:               # the port went down: its namespace is going
                    return
                if address[2] == PACKET_OUTGOING:
                    continue
                if loss and rng.random() < loss:
                    stats[d]['lost'] += 1
                    continue
                stats[d]['frames'] += 1
                stats[d]['bytes'] += len(frame)
                frame = bytearray(frame)
                clear_udp_checksum(frame)
                in_flight[d].append((time.monotonic() + delay, bytes(frame)))


if __name__ == '__main__':
    main()
