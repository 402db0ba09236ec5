"""Install the Debian packages MetaNav needs before the Python ones.

open3d-cpu links against ``libusb-1.0.so.0``; a fresh Debian/Ubuntu machine may lack it, and the
import then fails deep inside Open3D. This script checks for each shared library and installs the
package that provides it with apt-get (directly as root, through sudo otherwise). On systems without
apt-get it only reports what is missing.
"""

from __future__ import annotations

import ctypes.util
import os
import shutil
import subprocess
import sys

# shared library name -> Debian package that ships it
REQUIRED_LIBRARIES = {"usb-1.0": "libusb-1.0-0", "gomp": "libgomp1"}


def missing_packages() -> list[str]:
    """Debian packages whose shared library the dynamic loader cannot find."""
    return [pkg for lib, pkg in REQUIRED_LIBRARIES.items() if ctypes.util.find_library(lib) is None]


def install(packages: list[str]) -> int:
    apt = shutil.which("apt-get")
    if apt is None:
        print(f"metanav: please install these system packages yourself: {' '.join(packages)}")
        return 0
    prefix: list[str] = [] if os.geteuid() == 0 else ["sudo"]
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    cmd = prefix + [apt, "install", "-y", "-q", *packages]
    if subprocess.run(cmd, env=env, check=False).returncode != 0:
        subprocess.run(prefix + [apt, "update", "-q"], env=env, check=False)
        return subprocess.run(cmd, env=env, check=False).returncode
    return 0


def main() -> int:
    packages = missing_packages()
    if not packages:
        return 0
    print(f"metanav: installing system packages: {' '.join(packages)}")
    return install(packages)


if __name__ == "__main__":
    sys.exit(main())
