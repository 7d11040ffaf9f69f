#!/usr/bin/env python3
"""A client written without the tool: a plain socket to the virtual board.

Usage: python_client.py HOST PORT

Sends requests with and without checksums, a wrong checksum and a line of
random bytes, and checks each reply; exits non-zero on the first mismatch.
"""
import random
import socket
import sys


def checksum(body: bytes) -> int:
    n = 0
    for b in body:
        n ^= b
    return n


def main() -> int:
    host, port = sys.argv[1], int(sys.argv[2])
    sock = socket.create_connection((host, port), timeout=10)
    reader = sock.makefile("rb")
    passed = 0

    def ask(line: bytes) -> str:
        sock.sendall(line + b"\n")
        while True:
            raw = reader.readline()
            if not raw:
                raise SystemExit(f"connection closed after {line!r}")
            if not raw.endswith(b"\r\n"):
                raise SystemExit(f"reply without CRLF: {raw!r}")
            text = raw[:-2].decode("ascii")
            # Unsolicited lines are not replies.
            if not text.startswith(("T ", "fault ")):
                return text

    def check(line: bytes, want) -> None:
        nonlocal passed
        got = ask(line)
        ok = want(got) if callable(want) else got == want
        if not ok:
            raise SystemExit(f"{line!r}: got {got!r}, want {want!r}")
        passed += 1

    def sealed(reply: str) -> bool:
        body, _, n = reply.rpartition(" *")
        return n.isdigit() and int(n) == checksum(body.encode())

    check(b"i", lambda r: r.startswith("ok erl-drive ") and "virtual board" in r)
    check(b"g motor.j", "ok 1.54e-2")
    body = b"g motor.j"
    check(body + b" *%d" % checksum(body), lambda r: r.startswith("ok 1.54e-2 *") and sealed(r))
    check(body + b" *%d" % (checksum(body) ^ 1), "err bad-checksum")
    rng = random.Random(15)
    noise = bytes(rng.randrange(1, 256) for _ in range(60)).replace(b"\n", b"").replace(b"\r", b"")
    check(noise, lambda r: r in ("err not-ascii", "err bad-checksum"))
    check(b"x" * 200, "err too-long")
    check(b"s speed.k_omega 10", "err param speed.k_omega must be finite and < 0")
    check(b"f", "ok none")
    sock.close()
    print(f"python client: {passed} checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
