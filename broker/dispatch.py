"""Method dispatch with the service lifecycle guard (APIGuard style).

States: created -> (setup) -> ready -> (finalize) -> finalized. Calling a method out of
order raises LifecycleError, e.g. "advance called before setup (state: created)".
Used by the service runner (wire calls, with type checks) and by the library transport
(direct in-process calls, no serialisation).
"""

from __future__ import annotations

import os
import socket
import time
from typing import Any

from broker.errors import ArgumentTypeError, LifecycleError, MethodNotFound


class Dispatcher:
    """Calls methods of one Service object, checking order and (for wire calls) types."""

    def __init__(self, service: Any, component: str | None = None):
        iface = getattr(type(service), "INTERFACE", None)
        if iface is None:
            raise TypeError(f"{type(service).__name__} is not a generated Service subclass "
                            "(it has no INTERFACE attribute)")
        self.service, self.iface = service, iface
        self.component = component or iface.name
        has_setup = any(m.role == "setup" for m in iface.methods.values())
        self.state = "created" if has_setup else "ready"
        self.started = time.time()
        self.calls = 0

    def _guard(self, method: str):
        info = self.iface.methods.get(method)
        if info is None:
            raise MethodNotFound("MethodNotFound", f"{self.iface.name} has no method {method!r} "
                                 f"(methods: {', '.join(sorted(self.iface.methods))})", "",
                                 self.component)
        st = self.state
        if st == "finalized":
            raise LifecycleError("LifecycleError", f"{method} called after finalize "
                                 "(state: finalized)", "", self.component)
        if info.role == "setup" and st != "created":
            raise LifecycleError("LifecycleError", f"{method} called twice (state: {st})", "",
                                 self.component)
        if info.role != "setup" and info.requires_setup and st == "created":
            setup = next(n for n, m in self.iface.methods.items() if m.role == "setup")
            raise LifecycleError("LifecycleError", f"{method} called before {setup} "
                                 f"(state: {st})", "", self.component)
        return info

    def _after(self, info) -> None:
        self.calls += 1
        if info.role == "setup":
            self.state = "ready"
        elif info.role == "finalize":
            self.state = "finalized"

    def call_local(self, method: str, args: tuple) -> Any:
        """In-process call: arguments are passed as they are (library transport)."""
        info = self._guard(method)
        result = getattr(self.service, method)(*args)
        self._after(info)
        return result

    def call_wire(self, method: str, args: Any) -> Any:
        """Call with plain wire data: check and convert arguments, convert the result."""
        info = self._guard(method)
        if not isinstance(args, dict):
            raise ArgumentTypeError(f"{method}: arguments must be a map of name -> value")
        plan = self.iface.plans[method]
        if args.keys() != plan.name_set:
            names = plan.names
            missing = [n for n in names if n not in args]
            extra = [n for n in args if n not in names]
            raise ArgumentTypeError(f"{method}: arguments do not match the interface: "
                                    f"missing {missing}, unexpected {extra}")
        call_args = [conv(args[n], path) for n, conv, path in
                     zip(plan.names, plan.args_from_wire, plan.service_paths, strict=True)]
        result = getattr(self.service, method)(*call_args)
        out = plan.result_to_wire(result, f"{method} result")
        self._after(info)
        return out

    def describe(self) -> dict:
        """What `_describe` answers: identity, version, hash, methods, state."""
        i = self.iface
        return {"component": self.component, "interface": i.name, "version": i.version,
                "hash": i.hash, "state": self.state, "pid": os.getpid(),
                "host": socket.gethostname(), "uptime_s": time.time() - self.started,
                "calls": self.calls,
                "methods": {n: {"args": [[a, str(t)] for a, t in m.args], "returns": str(m.returns),
                                "advances": m.advances, "role": m.role}
                            for n, m in i.methods.items()}}
