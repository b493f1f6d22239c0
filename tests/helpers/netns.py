"""Two hosts on one machine: network namespaces joined by a veth pair, with nftables faults.

``TwoHosts`` makes namespaces ``<tag>a`` (10.231.N.1) and ``<tag>b`` (10.231.N.2), each with
its own loopback and one end of the veth pair, and removes them on exit. Faults are nftables
rules in host b's ``inet spline_fault`` table, on the veth only (each host's loopback is left
alone): ``loss(percent)`` drops that share of UDP datagrams in each direction (``numgen random``),
``partition()`` drops every datagram until ``heal()``.

``unavailable()`` says why the machine cannot do this (not root, no ``ip``/``nft``, namespaces
refused), or returns None.
"""
from __future__ import annotations

import os
import shutil
import subprocess

__all__ = ["TwoHosts", "unavailable", "cyclone_uri"]

TABLE = "spline_fault"


def _run(*cmd: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(list(cmd), capture_output=True, text=True, check=check, timeout=30)


def unavailable() -> str | None:
    """Why two namespaces with nftables cannot be made here, or None if they can."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    for tool, pkg in (("ip", "iproute2"), ("nft", "nftables")):
        if shutil.which(tool) is None:
            return f"'{tool}' not found (Debian package {pkg})"
    probe = f"splprobe{os.getpid()}"
    made = _run("ip", "netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"'ip netns add' failed: {made.stderr.strip()}"
    try:
        nft = _run("ip", "netns", "exec", probe, "nft", "add", "table", "inet", TABLE, check=False)
        if nft.returncode != 0:
            return f"nftables refused in a namespace: {nft.stderr.strip()}"
    finally:
        _run("ip", "netns", "del", probe, check=False)
    return None


def cyclone_uri(own: str, peer: str) -> str:
    """Cyclone configuration for a host of the pair: its veth address only, unicast discovery of
    the peer (and of itself), multicast for participant discovery only; plus the shipped
    lossy-link settings (fast heartbeats and NACKs), merged after it."""
    from spline_msgs_py.runtime.dds_config import LOSSY_LINK_CONFIG, MAX_PARTICIPANTS_PER_HOST

    return (
        '<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">'
        f'<General><Interfaces><NetworkInterface address="{own}" multicast="true"/></Interfaces>'
        '<AllowMulticast>spdp</AllowMulticast></General>'
        '<Discovery><ParticipantIndex>auto</ParticipantIndex>'
        f'<MaxAutoParticipantIndex>{MAX_PARTICIPANTS_PER_HOST - 1}</MaxAutoParticipantIndex>'
        f'<Peers><Peer address="{own}"/><Peer address="{peer}"/></Peers></Discovery>'
        '</Domain></CycloneDDS>,' + LOSSY_LINK_CONFIG
    )


class TwoHosts:
    """Namespaces ``a`` and ``b`` joined by a veth pair (``with TwoHosts() as net: ...``)."""

    def __init__(self, tag: str | None = None) -> None:
        n = os.getpid() % 250 + 1
        self.tag = tag or f"spl{os.getpid()}"
        self.ns = {"a": f"{self.tag}a", "b": f"{self.tag}b"}
        self.ip = {"a": f"10.231.{n}.1", "b": f"10.231.{n}.2"}
        self.dev = {"a": f"v{self.tag}a"[:15], "b": f"v{self.tag}b"[:15]}

    # -- set-up -----------------------------------------------------------------------------------
    def __enter__(self) -> "TwoHosts":
        try:
            for h in "ab":
                _run("ip", "netns", "add", self.ns[h])
            _run("ip", "link", "add", self.dev["a"], "netns", self.ns["a"], "type", "veth",
                 "peer", "name", self.dev["b"], "netns", self.ns["b"])
            for h in "ab":
                self.sh(h, "ip", "addr", "add", f"{self.ip[h]}/24", "dev", self.dev[h])
                self.sh(h, "ip", "link", "set", "lo", "up")
                self.sh(h, "ip", "link", "set", self.dev[h], "up")
            ping = self.sh("a", "ping", "-c", "1", "-W", "5", self.ip["b"], check=False)
            if ping.returncode != 0 and shutil.which("ping"):
                raise RuntimeError(f"veth link does not answer: {ping.stdout}{ping.stderr}")
            self.sh("b", "nft", "add", "table", "inet", TABLE)
            for chain, hook in (("rx", "input"), ("tx", "output")):
                self.sh("b", "nft", "add", "chain", "inet", TABLE, chain,
                        f"{{ type filter hook {hook} priority 0 ; policy accept ; }}")
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        for h in "ab":
            _run("ip", "netns", "del", self.ns[h], check=False)  # the veth pair goes with them

    # -- use --------------------------------------------------------------------------------------
    def sh(self, host: str, *cmd: str, check: bool = True) -> subprocess.CompletedProcess:
        """Run a command in ``host``'s namespace."""
        return _run("ip", "netns", "exec", self.ns[host], *cmd, check=check)

    def prefix(self, host: str) -> list[str]:
        """Command words that run a program in ``host``'s namespace."""
        return ["ip", "netns", "exec", self.ns[host]]

    def dds_env(self, host: str) -> dict[str, str]:
        """Environment of a Cyclone node on ``host``."""
        other = "b" if host == "a" else "a"
        return {"CYCLONEDDS_URI": cyclone_uri(self.ip[host], self.ip[other])}

    def _rules(self, *match: str) -> None:
        self.sh("b", "nft", "flush", "table", "inet", TABLE)
        for chain, direction in (("rx", "iifname"), ("tx", "oifname")):
            self.sh("b", "nft", "add", "rule", "inet", TABLE, chain, direction, self.dev["b"], *match, "counter",
                    "drop")

    def loss(self, percent: int) -> None:
        """Drop ``percent`` % of the UDP datagrams in each direction of the link."""
        self._rules("meta", "l4proto", "udp", "numgen", "random", "mod", "100", "<", str(int(percent)))

    def partition(self) -> None:
        """Drop everything on the link until :meth:`heal`."""
        self._rules()

    def heal(self) -> None:
        self.sh("b", "nft", "flush", "table", "inet", TABLE)

    def dropped(self) -> int:
        """Packets the fault rules have dropped since they were last set (their ``counter``s)."""
        out = self.sh("b", "nft", "list", "table", "inet", TABLE).stdout
        return sum(int(w) for line in out.splitlines() if "packets" in line
                   for w in [line.split("packets", 1)[1].split()[0]])
