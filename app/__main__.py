"""`python -m app [--host H] [--port N] [--preset NAME]`: serve the teaching app."""

from __future__ import annotations

import argparse
import sys
import time

from app.server import DEFAULT_HOST, DEFAULT_PORT, DEFAULT_PRESET, PortInUseError, TeachingApp
from walking.presets import PRESETS

EXIT_PORT_IN_USE = 2
EXIT_CANNOT_LISTEN = 2
LAN_HOSTS = ("0.0.0.0", "::", "")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m app", description=__doc__)
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help=f"address to listen on (default {DEFAULT_HOST}; 0.0.0.0 opens "
                        "the app to your network)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"TCP port (default {DEFAULT_PORT}); the app exits if it is taken")
    parser.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                        help=f"parameter set to start with (default {DEFAULT_PRESET})")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.host in LAN_HOSTS:
        print(f"WARNING: listening on {args.host or 'all interfaces'}: anyone who can reach "
              "this machine can open the page and control the simulation (viser has no "
              "authentication). Use the default 127.0.0.1 unless you mean it.",
              file=sys.stderr)
    try:
        app = TeachingApp(args.host, args.port, args.preset)
    except PortInUseError as err:
        print(f"error: {err}. Stop the program using it or pick another with --port.",
              file=sys.stderr)
        return EXIT_PORT_IN_USE
    except OSError as err:  # an unknown host name, an address not on this machine
        print(f"error: cannot listen on {args.host}:{args.port}: {err}", file=sys.stderr)
        return EXIT_CANNOT_LISTEN
    print("loading the robot and the simulation...", flush=True)
    app.start()
    print(f"iCub walking app ready: open {app.url} (Ctrl+C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("stopping")
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
