"""Install the Debian packages MetaNav needs before the Python ones.

open3d-cpu links against ``libusb-1.0.so.0``; a fresh Debian/Ubuntu machine may lack it, and the
import then fails deep inside Open3D. This script checks for each shared library and installs the
package that provides it with apt-get (directly as root, through sudo otherwise). On systems without
apt-get it only reports what is missing.

Optional packages (Debian's ``chromium``, for the tests that render ``report.html`` in a real
browser) are installed the same way, but a failure to get them never fails the install: those
tests then skip and say why.
"""

from __future__ import annotations

import ctypes.util
import os
import shutil
import subprocess
import sys

# shared library name -> Debian package that ships it
REQUIRED_LIBRARIES = {"usb-1.0": "libusb-1.0-0", "gomp": "libgomp1"}
# executable name -> Debian package; nice to have (browser tests of the run page), never required
OPTIONAL_PROGRAMS = {"chromium": "chromium"}


def missing_packages() -> list[str]:
    """Debian packages whose shared library the dynamic loader cannot find."""
    return [pkg for lib, pkg in REQUIRED_LIBRARIES.items() if ctypes.util.find_library(lib) is None]


def missing_optional() -> list[str]:
    """Optional Debian packages whose program is not on PATH."""
    return [pkg for prog, pkg in OPTIONAL_PROGRAMS.items() if shutil.which(prog) is None]


def _apt_prefix() -> list[str]:
    return [] if os.geteuid() == 0 else ["sudo"]


def install(packages: list[str]) -> int:
    """apt-get install ``packages`` (apt-get update first when the install fails); the exit code."""
    apt = shutil.which("apt-get")
    if apt is None:
        print(f"metanav: please install these system packages yourself: {' '.join(packages)}")
        return 0
    prefix = _apt_prefix()
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    cmd = prefix + [apt, "install", "-y", "-q", "--no-install-recommends", *packages]
    if subprocess.run(cmd, env=env, check=False).returncode != 0:
        subprocess.run(prefix + [apt, "update", "-q"], env=env, check=False)
        return subprocess.run(cmd, env=env, check=False).returncode
    return 0


def main() -> int:
    status = 0
    packages = missing_packages()
    if packages:
        print(f"metanav: installing system packages: {' '.join(packages)}")
        status = install(packages)
    optional = missing_optional()
    if optional and shutil.which("apt-get") is not None:
        print(f"metanav: installing optional system packages (browser tests): {' '.join(optional)}")
        if install(optional) != 0:
            print(
                f"metanav: could not install {' '.join(optional)}; the browser tests of report.html will skip",
                file=sys.stderr,
            )
    return status


if __name__ == "__main__":
    sys.exit(main())
