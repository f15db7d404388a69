"""The headless OpenGL context: moderngl on EGL (Mesa's llvmpipe without a GPU).

moderngl is imported here, inside the function, so every other command runs
without it (and without libEGL) installed.
"""

from __future__ import annotations

from ..errors import ResourceError

# Debian / Ubuntu packages: EGL, Mesa's EGL driver, libGL (glcontext loads it) and llvmpipe.
INSTALL_HINT = "apt-get install libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri"
GL_VERSION = 330


class GLUnavailableError(ResourceError):
    """No OpenGL through EGL on this machine (exit status 2, as for other missing resources)."""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:160]


def create_context():
    """A standalone moderngl context on the EGL backend, OpenGL 3.3 or newer.

    Raises GLUnavailableError with a one-line reason and the install command.
    """
    try:
        import moderngl
    except ImportError as exc:
        raise GLUnavailableError(
            f"preview needs the Python package moderngl ({_first_line(exc)}); "
            "install it with: pip install moderngl"
        ) from None
    try:
        # moderngl's stub types each **settings value as Dict[str, Any]; backend is a str.
        return moderngl.create_standalone_context(backend="egl", require=GL_VERSION)  # type: ignore[arg-type]
    except Exception as exc:  # glcontext raises plain Exceptions for every EGL failure
        raise GLUnavailableError(
            f"preview needs OpenGL {GL_VERSION // 100}.{GL_VERSION % 100 // 10} through EGL, "
            f"which this machine lacks ({_first_line(exc)}); install it with: {INSTALL_HINT}"
        ) from None
