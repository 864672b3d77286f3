"""`python -m app [--host H] [--lan] [--port N] [--preset NAME] [--teacher]`: serve the
teaching app.

By default the app listens on 127.0.0.1 only. Opening it to the network takes an
explicit `--lan` (and prints a warning): viser has no authentication, so anyone who can
reach the port can control the simulation. `--teacher` limits control to the teacher
(see `app.guard`): the console prints a teacher link carrying a secret token. Ctrl+C
(SIGINT) or SIGTERM stops the app and its sim process.
"""

from __future__ import annotations

import argparse
import ipaddress
import signal
import sys
import time

# Ctrl+C while the imports below load (about half a second) ends the program quietly;
# main() turns it back into KeyboardInterrupt, which it handles.
signal.signal(signal.SIGINT, lambda _signum, _frame: sys.exit(0))

from app.server import (  # noqa: E402
    DEFAULT_HOST,
    DEFAULT_PORT,
    DEFAULT_PRESET,
    PortInUseError,
    TeachingApp,
)
from walking.presets import PRESETS  # noqa: E402

EXIT_PORT_IN_USE = 2
EXIT_CANNOT_LISTEN = 2
EXIT_BAD_HOST = 2
LAN_HOST = "0.0.0.0"  # --lan without --host: every interface
LOOPBACK_NAMES = ("localhost",)
MAIN_LOOP_SLEEP_S = 1.0


def is_loopback(host: str) -> bool:
    """True for loopback addresses (127.0.0.0/8, ::1) and "localhost"."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may resolve to anything
        return False


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m app", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--host", default=None,
                        help=f"address to listen on (default {DEFAULT_HOST}; with --lan "
                        f"{LAN_HOST}); any non-loopback address needs --lan")
    parser.add_argument("--lan", action="store_true",
                        help="open the app to your network (prints a warning)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"TCP port (default {DEFAULT_PORT}); the app exits if it is taken")
    parser.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                        help=f"parameter set to start with (default {DEFAULT_PRESET})")
    parser.add_argument("--teacher", action="store_true",
                        help="teacher mode: only the teacher (the first client, or whoever "
                        "opens the printed teacher link) controls; the others watch")
    return parser.parse_args(argv)


def _terminated(_signum: int, _frame: object) -> None:
    """SIGTERM (a service manager, a test's terminate()) stops the app as Ctrl+C does.
    Killed outright instead, a sim process still building its walker would go on for
    tens of seconds before it notices that its parent is gone."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _terminated)
    args = parse_args(argv)
    host = args.host if args.host is not None else (LAN_HOST if args.lan else DEFAULT_HOST)
    if not is_loopback(host):
        if not args.lan:
            print(f"error: --host {host} would open the app beyond this machine; add --lan "
                  "if you mean it (viser has no authentication)", file=sys.stderr)
            return EXIT_BAD_HOST
        print(f"WARNING: listening on {host}: anyone who can reach this machine can open "
              "the page and control the simulation (viser has no authentication). Use "
              f"--teacher to limit control, or the default {DEFAULT_HOST}.", file=sys.stderr)
    try:
        app = TeachingApp(host, args.port, args.preset, teacher=args.teacher)
    except PortInUseError as err:
        print(f"error: {err}. Stop the program using it or pick another with --port.",
              file=sys.stderr)
        return EXIT_PORT_IN_USE
    except OSError as err:  # an unknown host name, an address not on this machine
        print(f"error: cannot listen on {host}:{args.port}: {err}", file=sys.stderr)
        return EXIT_CANNOT_LISTEN
    except KeyboardInterrupt:  # Ctrl+C before the app exists: nothing to stop yet
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print("stopping", flush=True)
        return 0
    try:  # Ctrl+C while loading stops the app as cleanly as later (from this line on:
        # a SIGTERM sent as soon as the line is read lands while print still returns)
        print("loading the robot and the simulation...", flush=True)
        app.start()
        if app.teacher_url:
            print(f"teacher mode: the first client to connect controls, the others watch. "
                  f"Teacher link (keep it private): {app.teacher_url}", flush=True)
        print(f"iCub walking app ready: open {app.url} (Ctrl+C to stop)", flush=True)
        while True:
            time.sleep(MAIN_LOOP_SLEEP_S)
    except KeyboardInterrupt:
        # A second Ctrl+C must not cut the shutdown short (it is bounded: the sim process
        # is stopped, then terminated).
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print("stopping", flush=True)
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
