"""The system (Debian) packages the tests, ``make ui`` and ``make server`` need, and how to get them.

One list for ``make deps`` (which ``make test`` and ``.ci/run`` run), for the tests whose dependency
is missing (they fail with :func:`instruction`, the line ``make deps`` prints when it cannot install)
and for the tracking server's own error. Standard library only: ``make deps`` runs it with the system
Python, before the virtual environment exists (``python3 sensemap_bench/sysdeps.py install``).
"""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
from collections.abc import Iterable

#: Debian package -> the executable it provides (looked up on PATH; PostgreSQL's server binaries also
#: in /usr/lib/postgresql/<version>/bin, where Debian keeps them off PATH).
PACKAGES: dict[str, str] = {
    "chromium": "chromium",
    "chromium-driver": "chromedriver",
    "postgresql": "initdb",
}


def binary(package: str) -> str | None:
    """Path of the executable ``package`` provides, or None when it is not installed."""
    name = PACKAGES[package]
    found = shutil.which(name)
    if found or package != "postgresql":
        return found
    versions = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"), key=lambda p: int(p.split("/")[4]))
    return versions[-1] if versions else None


def missing(packages: Iterable[str] = PACKAGES) -> list[str]:
    """The system ``packages`` whose binary is not on this machine."""
    return [p for p in packages if binary(p) is None]


def install_command(packages: Iterable[str]) -> str:
    """The exact command that installs ``packages`` (``sudo`` only when not root)."""
    sudo = "" if os.geteuid() == 0 else "sudo "
    return f"{sudo}apt-get install -y {' '.join(packages)}"


def instruction(packages: Iterable[str]) -> str:
    """One line: what is missing and the command that installs it."""
    packages = list(packages)
    return (
        f"missing system package(s) {', '.join(packages)}: run `make deps` "
        f"(as root) or `{install_command(packages)}`"
    )


def problem(*packages: str) -> str | None:
    """:func:`instruction` for those of ``packages`` that are missing, None when all are installed."""
    absent = missing(packages or PACKAGES)
    return instruction(absent) if absent else None


def install(packages: Iterable[str] = PACKAGES) -> int:
    """Install the missing ``packages`` with apt-get when root on Debian; otherwise print the command.

    Returns the exit status for ``make deps``: 0 when everything is present afterwards.
    """
    packages = list(packages)
    absent = missing(packages)
    if not absent:
        print(f"system packages present: {', '.join(packages)}")
        return 0
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        print(f"error: {instruction(absent)}", file=sys.stderr)
        return 1
    print(f"installing system packages: {' '.join(absent)} (apt-get)", flush=True)
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    lock = ["-o", "DPkg::Lock::Timeout=600"]  # another apt run on the machine: wait for it
    for cmd in (["apt-get", *lock, "update", "-qq"], ["apt-get", *lock, "install", "-y", "-qq", *absent]):
        if subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, check=False).returncode != 0:
            print(f"error: `{' '.join(cmd)}` failed; {instruction(absent)}", file=sys.stderr)
            return 1
    still = missing(absent)
    if still:
        print(f"error: installed, yet still {instruction(still)}", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """``install`` or ``check`` the system packages from the command line; returns the exit code."""
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("install", "check"))
    parser.add_argument("packages", nargs="*", help=f"default: all of {', '.join(PACKAGES)}")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.packages) - set(PACKAGES))
    if unknown:
        parser.error(f"unknown package(s) {', '.join(unknown)}; known: {', '.join(PACKAGES)}")
    packages = args.packages or list(PACKAGES)
    if args.action == "install":
        return install(packages)
    text = problem(*packages)
    print(text or f"system packages present: {', '.join(packages)}", file=sys.stderr if text else sys.stdout)
    return 1 if text else 0


if __name__ == "__main__":
    sys.exit(main())
