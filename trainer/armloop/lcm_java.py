"""LCM's Java side: lcm-spy, lcm.jar and the project's types jar.

PyPI's lcm wheel ships lcm-spy (a shell script that runs lcm.spy.Spy with
lcm.jar, jchart2d and its two dependencies on the class path) and lcm.jar.
lcm-spy finds message classes on the CLASSPATH environment variable: every
class there with an LCM_FINGERPRINT field becomes decodable, looked up by the
fingerprint each message starts with. The build writes the project's
classes to build/<preset>/lcm_types/armloop_lcm_types.jar (ARMLOOP_BUILD_JAVA).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from armloop import paths


class LcmJavaError(RuntimeError):
    """Something lcm-spy needs is missing; the message says what to do."""


def _lcm_prefix() -> Path:
    """The wheel's install prefix (site-packages/), which holds bin/ and share/java/."""
    try:
        import lcm
    except ImportError as e:
        raise LcmJavaError(f"the lcm Python package is missing ({e}); run ./armloop build to set up .venv")
    return Path(lcm.__file__).resolve().parent.parent


def lcm_spy_script() -> Path:
    path = _lcm_prefix() / "bin" / "lcm-spy"
    if not path.is_file():
        raise LcmJavaError(f"lcm-spy not found at {path} (the PyPI lcm wheel ships it)")
    return path


def lcm_logger_binary() -> Path:
    path = _lcm_prefix() / "bin" / "lcm-logger"
    if not path.is_file():
        raise LcmJavaError(f"lcm-logger not found at {path} (the PyPI lcm wheel ships it)")
    return path


def spy_class_path() -> list[Path]:
    """The jars lcm-spy itself runs with (lcm.jar first), as its script lists them."""
    java_dir = _lcm_prefix() / "share" / "java"
    jars = [java_dir / name for name in
            ("lcm.jar", "jchart2d-3.2.2.jar", "xmlgraphics-commons-1.3.1.jar", "jide-oss-2.9.7.jar")]
    missing = [str(j) for j in jars if not j.is_file()]
    if missing:
        raise LcmJavaError(f"lcm-spy's jars are missing: {', '.join(missing)}")
    return jars


def types_jar(preset: str | None = None) -> Path:
    """The project's LCM types jar; a clear error when it is not built."""
    jar = paths.lcm_java_jar(preset)
    if not jar.is_file():
        build = paths.build_dir(preset)
        raise LcmJavaError(
            f"LCM types jar not found at {jar}: build first (./armloop build, or "
            f"cmake --build {build}); it needs a JDK and ARMLOOP_BUILD_JAVA=ON")
    return jar


def java_executable(tool: str = "java") -> str:
    path = shutil.which(tool)
    if path is None:
        raise LcmJavaError(f"'{tool}' not found: install a JDK (Debian: openjdk-17-jdk-headless)")
    return path


def spy_environment(jar: Path) -> dict:
    """The environment lcm-spy runs with: this one, the types jar first on CLASSPATH."""
    env = dict(os.environ)
    rest = env.get("CLASSPATH")
    env["CLASSPATH"] = str(jar) + (os.pathsep + rest if rest else "")
    return env
