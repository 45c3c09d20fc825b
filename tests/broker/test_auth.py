"""Authenticated local links, each attack replayed.

During a `--transport tcp` run another local user (uid 65534) found the services with
`_describe` and stopped SPH with `_shutdown`. Now tcp is always CurveZMQ (per-run keys
from the launcher), ipc sockets live in a 0700 directory, and every method, the built-ins
included, needs the interface hash. The uid test runs a real client as uid 65534.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import msgpack
import pytest
import zmq

from broker import keys, transport, wire
from broker.errors import ConnectError, RemoteInterfaceMismatch, SecurityError
from broker.launcher import Launcher, ServiceProcess
from tests.broker.conftest import TARGET
from tests.broker.iface.echo import EchoClient

NOBODY = 65534

# Run as another user: knows the endpoints and the interface hash (both are no secret),
# has no keys. argv[1]: JSON list of targets; prints what answered.
CLIENT = r'''
import json, os, socket, sys, time
import msgpack, zmq
out = {"uid": os.getuid(), "results": []}
ctx = zmq.Context()
targets = json.loads(sys.argv[1])
socks = []
for t in targets:                          # every request sent, then all awaited at once
    s = ctx.socket(zmq.DEALER)
    s.setsockopt(zmq.LINGER, 0)
    if t.get("server_key"):                # a CURVE client with a key pair of its own
        pub, sec = (t["client"][0].encode(), t["client"][1].encode()) if t.get("client") \
            else zmq.curve_keypair()
        s.curve_publickey, s.curve_secretkey = pub, sec
        s.curve_serverkey = t["server_key"].encode()
    s.connect(t["endpoint"])
    if t["hb"]:
        s.send(msgpack.packb({"v": 1, "hb": 1}))
    else:
        for i, m in enumerate(t["methods"]):
            s.send(msgpack.packb({"v": 1, "id": i + 1, "iface": "Echo", "hash": t["hash"],
                                  "method": m, "args": {}}))
    socks.append(s)
poller = zmq.Poller()
for s in socks:
    poller.register(s, zmq.POLLIN)
answered, t_end = set(), time.monotonic() + 2.5
while time.monotonic() < t_end and len(answered) < len(socks):
    for s, _ in poller.poll(max(1, int(1000 * (t_end - time.monotonic())))):
        answered.add(socks.index(s))
        poller.unregister(s)
for i, (t, s) in enumerate(zip(targets, socks)):
    s.close(0)
    r = {"endpoint": t["endpoint"], "hb": t["hb"], "answered": i in answered}
    if t["endpoint"].startswith("ipc://"):
        u = socket.socket(socket.AF_UNIX)
        try:
            u.connect(t["endpoint"][len("ipc://"):])
            r["unix_connect"] = "connected"
        except OSError as e:
            r["unix_connect"] = type(e).__name__
        u.close()
    out["results"].append(r)
try:
    for p in json.loads(sys.argv[2]):
        os.listdir(p)
    out["keys"] = "readable"
except OSError as e:
    out["keys"] = type(e).__name__
print(json.dumps(out))
'''


def _pythons() -> list[tuple[str, dict]]:
    """Interpreters another user may be able to run: this one, or (a venv whose base lives
    in root's home) the system's of the same version with this venv's packages."""
    import sysconfig

    site = sysconfig.get_paths()["purelib"]
    v = f"{sys.version_info[0]}.{sys.version_info[1]}"
    return [(sys.executable, {}), (f"/usr/bin/python{v}", {"PYTHONPATH": site}),
            (f"/usr/local/bin/python{v}", {"PYTHONPATH": site})]


def _as_uid(uid: int | None, targets: list[dict], paths: list[str]) -> dict:
    def drop() -> None:
        os.setgroups([])
        os.setgid(uid)
        os.setuid(uid)

    why = []
    for exe, env in _pythons():
        try:
            r = subprocess.run([exe, "-c", CLIENT, json.dumps(targets), json.dumps(paths)],
                               capture_output=True, text=True, timeout=120, cwd="/",
                               env={"PATH": "/usr/bin:/bin", "HOME": "/", **env},
                               preexec_fn=drop if uid is not None else None)
        except OSError as e:                       # not executable by that uid
            why.append(f"{exe}: {e.strerror}")
            continue
        if r.returncode == 0:
            return json.loads(r.stdout)
        why.append(f"{exe}: {r.stderr.strip()[-200:]}")
    pytest.skip(f"cannot run a client as uid {uid}: {'; '.join(why)}")


def _targets(proc: ServiceProcess, methods: list[str], server_key: str | None = None,
             client: tuple[str, str] | None = None) -> list[dict]:
    base = {"hash": EchoClient.INTERFACE.hash, "methods": methods, "server_key": server_key,
            "client": client}
    return [{**base, "endpoint": proc.endpoint, "hb": False},
            {**base, "endpoint": proc.hb_endpoint, "hb": True}]


def test_another_user_cannot_reach_the_services_of_a_run() -> None:
    if os.geteuid() != 0:
        pytest.skip("running a client as another uid needs root")
    with Launcher() as launcher:
        c_tcp = launcher.start(EchoClient, TARGET, name="echo-tcp", transport_name="tcp")
        c_ipc = launcher.start(EchoClient, TARGET, name="echo-ipc", transport_name="ipc")
        c_tcp.setup({})
        c_ipc.setup({})
        p_tcp, p_ipc = (s.process for s in launcher.started)
        key_dir, curve = launcher._run_keys.service("echo-tcp")
        server_key = curve.server_public.decode()
        attack = ["_describe", "_shutdown"]
        # uid 65534: plain, and CURVE with its own key pair and the (leaked) server key
        got = _as_uid(NOBODY, [*_targets(p_tcp, attack), *_targets(p_tcp, attack, server_key),
                               *_targets(p_ipc, attack)],
                      [str(launcher._run_keys.root), str(transport.private_ipc_dir())])
        assert got["uid"] == NOBODY
        assert [r for r in got["results"] if r["answered"]] == [], got
        assert {r.get("unix_connect") for r in got["results"]
                if r["endpoint"].startswith("ipc")} == {"PermissionError"}, got
        assert got["keys"] == "PermissionError"                # cannot read the run's keys
        # the same client, run by the run's own user (with the run's keys for tcp), is
        # answered: the refusals above are the uid's, not a broken harness
        ctl = _as_uid(None, [*_targets(p_tcp, ["_describe"], server_key,
                                       (curve.public.decode(), curve.secret.decode())),
                             *_targets(p_ipc, ["_describe"])], [])
        assert all(r["answered"] for r in ctl["results"]), ctl
        for c, p in ((c_tcp, p_tcp), (c_ipc, p_ipc)):
            assert p.poll() is None                           # _shutdown never arrived
            assert c.advance(3) == 3 and c.describe()["state"] == "ready"
        assert stat.S_IMODE(os.stat(launcher._run_keys.root).st_mode) == 0o700
        assert stat.S_IMODE(os.stat(transport.private_ipc_dir()).st_mode) == 0o700
        run_keys = launcher._run_keys.root
    assert not run_keys.exists()                              # per-run keys removed


def test_tcp_is_curve_even_on_loopback(tmp_path) -> None:
    with pytest.raises(SecurityError, match="tcp is always CurveZMQ, loopback included"):
        transport.bind_router("tcp://127.0.0.1:0")
    with Launcher() as launcher:
        c = launcher.start(EchoClient, TARGET, name="echo", transport_name="tcp")
        c.setup({})
        ep = launcher.started[-1].process.endpoint
        assert ep.startswith("tcp://127.0.0.1:")
        pub, sec = zmq.curve_keypair()
        own = transport.CurveClient(pub, sec, launcher._run_keys.service("echo")[1].server_public)
        for curve in (own, keys.user_client_curve()):      # keys not of this run: refused
            with pytest.raises(ConnectError, match="no answer"):
                EchoClient.connect(ep, curve=curve, connect_timeout=1.5)
        assert c.advance(1) == 1


def test_builtins_need_the_interface_hash(spawned) -> None:
    client, proc = spawned
    rpc = client.rpc
    for header in ({"method": "_shutdown", "hash": "0" * 64},
                   {"method": "_describe", "iface": "Other"},
                   {"method": "_ping", "hash": "f" * 64}):
        rid = rpc.new_id()
        rpc.send_raw(wire.encode({"v": 1, "id": rid, "iface": "Echo", "args": {},
                                  "hash": client.INTERFACE.hash, **header}))
        with pytest.raises(RemoteInterfaceMismatch, match=r"service speaks Echo 1\.2\.0"):
            rpc.wait(rid, "raw", timeout=5)
    assert proc.poll() is None and client.advance(1) == 1      # not shut down
    rid = rpc.new_id()                                        # with the hash: answered
    rpc.send_raw(wire.request(rid, "Echo", client.INTERFACE.hash, "_ping", {}))
    assert rpc.wait(rid, "raw", timeout=5)["state"] == "ready"


def test_ipc_sockets_need_a_private_directory(tmp_path) -> None:
    ep = transport.default_endpoint("ipc", "x")
    d = Path(ep[len("ipc://"):]).parent
    st = os.stat(d)
    assert stat.S_IMODE(st.st_mode) == 0o700 and st.st_uid == os.geteuid()
    assert d.name.startswith(f"wavecouple-{os.geteuid()}-")   # mkdtemp: a fresh name
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    os.chmod(shared, 0o755)
    for endpoint, why in ((f"ipc://{shared}/s.sock", "not private"),
                          ("ipc:///tmp/wavecouple-open.sock", "not private"),
                          ("ipc://@wavecouple-abstract", "abstract")):
        with pytest.raises(SecurityError, match=why):
            transport.bind_router(endpoint)
    link = tmp_path / "link"
    link.symlink_to(d)
    with pytest.raises(SecurityError, match="symlink"):
        transport.bind_router(f"ipc://{link}/s.sock")
    made = tmp_path / "new" / "dir"
    sock, actual = transport.bind_router(f"ipc://{made}/s.sock")    # made 0700
    sock.close(0)
    transport.cleanup_endpoint(actual)
    assert stat.S_IMODE(os.stat(made).st_mode) == 0o700
    with pytest.raises(SecurityError, match="not private"):
        transport.private_dir(shared)


def test_user_keys_are_made_private_and_refused_when_not(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("WAVECOUPLE_KEYS", str(tmp_path / "mine"))
    d = keys.user_keys()
    assert stat.S_IMODE(os.stat(d).st_mode) == 0o700
    assert stat.S_IMODE(os.stat(d / "client.key_secret").st_mode) == 0o600
    assert keys.user_keys() == d and keys.user_client_curve() == keys.user_client_curve()
    open_dir = tmp_path / "open"
    open_dir.mkdir()
    os.chmod(open_dir, 0o755)
    monkeypatch.setenv("WAVECOUPLE_KEYS", str(open_dir))
    with pytest.raises(SecurityError, match="not private"):
        keys.user_keys()


def test_public_bind_with_keys_still_works(tmp_path) -> None:
    """docs/cluster.md: `wavecouple serve --bind tcp://0.0.0.0:0 --keys DIR`."""
    kd = keys.create(tmp_path / "keys")
    proc = ServiceProcess(TARGET, name="public", bind="tcp://0.0.0.0:0", keys=kd,
                          log_dir=tmp_path)
    try:
        port = proc.endpoint.rsplit(":", 1)[1]
        c = EchoClient.connect(f"tcp://127.0.0.1:{port}", curve=keys.client_curve(kd),
                               process=proc)
        c.setup({})
        assert c.advance(2) == 2
        c.close()
        with pytest.raises(ConnectError, match="no answer"):       # the user's keys: no
            EchoClient.connect(f"tcp://127.0.0.1:{port}", connect_timeout=1.5)
    finally:
        proc.stop()


def test_a_shutdown_over_a_foreign_key_is_not_heard(tmp_path) -> None:
    """A CURVE client whose key is not authorised sends _shutdown: no answer, still up."""
    kd = keys.create(tmp_path / "keys")
    keys.create(tmp_path / "intruder")
    proc = ServiceProcess(TARGET, name="s", bind="tcp://127.0.0.1:0", keys=kd, log_dir=tmp_path)
    try:
        bad = keys.client_curve(tmp_path / "intruder")
        bad = transport.CurveClient(bad.public, bad.secret, keys.client_curve(kd).server_public)
        s = transport.connect_dealer(proc.endpoint, identity=b"intruder", curve=bad)
        # the refused handshake tears the connection down and it is made again: a send in
        # between finds no peer, and a DEALER then blocks, so the send may time out
        s.setsockopt(zmq.SNDTIMEO, 1500)
        try:
            s.send(msgpack.packb({"v": 1, "id": 1, "iface": "Echo",
                                  "hash": EchoClient.INTERFACE.hash, "method": "_shutdown",
                                  "args": {}}))
        except zmq.Again:
            pass
        assert not s.poll(1500)
        s.close(0)
        c = EchoClient.connect(proc.endpoint, curve=keys.client_curve(kd), process=proc)
        assert c.describe()["state"] == "created" and proc.poll() is None
        c.close()
    finally:
        proc.stop()
