"""The error types the command line turns into one line and exit code 2."""

from __future__ import annotations


def user_error_types() -> tuple[type[BaseException], ...]:
    """Return every subsystem's error base class (imported lazily so the CLI starts fast)."""
    from ctxnav.world.errors import WorldError

    types: list[type[BaseException]] = [WorldError]
    for module, name in (("ctxnav.nav.errors", "NavError"), ("ctxnav.observe.errors", "ObserverError"),
                         ("ctxnav.data.errors", "DatasetError"), ("ctxnav.models.errors", "ModelError"),
                         ("ctxnav.adapt.errors", "AdaptError"),
                         ("ctxnav.experiments.errors", "ExperimentError"),
                         ("ctxnav.evaluate.errors", "EvaluateError")):
        try:
            mod = __import__(module, fromlist=[name])
        except ImportError:
            continue
        types.append(getattr(mod, name))
    return tuple(types)
