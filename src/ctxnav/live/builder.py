"""Build a live core for a system string, as ``ctxnav run --system`` builds the mission's supervisor."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ctxnav.adapt.knowledge import KnowledgeBase
from ctxnav.adapt.mapek import MetacontrollerSettings
from ctxnav.adapt.systems import make_supervisor, parse_system, start_config
from ctxnav.live.core import LiveCore, LiveSettings
from ctxnav.live.errors import LiveError
from ctxnav.live.reconfig_map import ReconfigurationMap, load_reconfiguration_map
from ctxnav.observe.suite import ObserverSettings


def build_live_core(system: str, *, models_dir: str | os.PathLike[str] | None = None,
                    reconfiguration_map: ReconfigurationMap | str | Path | None = None,
                    observer_settings: ObserverSettings | None = None, settings: LiveSettings | None = None,
                    metacontroller: MetacontrollerSettings | None = None,
                    time_origin_ns: int | None = None, knowledge: KnowledgeBase | None = None) -> LiveCore:
    """Return a live core running ``system`` (``fixed:<config>``, ``mros``, ``mros_qm``).

    Args:
        system: the system string.
        models_dir: the models directory (``estimates.json``; model files for ``mros_qm``); needed by
            ``mros`` and ``mros_qm``.
        reconfiguration_map: a loaded map, a packaged map's name or a YAML path (default ``move_base``).
        observer_settings: the observers' settings.
        settings: the core's staleness limits and rates.
        metacontroller: the MAPE-K timing (default: the paper's).
        time_origin_ns: the stamp of ``t = 0``.
        knowledge: the knowledge base (default: one design per configuration of the models' estimates).

    Raises:
        LiveError: an adapting system without a models directory, or a bad map.
        AdaptError: an unknown system string.
        ModelError: an unreadable models directory (the message names the file).
    """
    spec = parse_system(system)
    start = start_config(system)
    mapping = (reconfiguration_map if isinstance(reconfiguration_map, ReconfigurationMap)
               else load_reconfiguration_map(reconfiguration_map))
    supervisor: Any = None
    if spec.kind != "fixed":
        if models_dir is None:
            raise LiveError(f"--system {system} needs --models DIR (estimates.json)")
        from ctxnav.models import load, load_estimates

        if knowledge is None:
            knowledge = KnowledgeBase.from_estimates(load_estimates(models_dir))
        models = load(models_dir) if spec.kind == "mros_qm" else None
        supervisor = make_supervisor(system, knowledge=knowledge, models=models, start_config=start,
                                     settings=metacontroller or MetacontrollerSettings())
        missing = [c for c in knowledge.configs if c not in mapping.configs]
        if missing:
            raise LiveError(f"{mapping.source}: the knowledge base's configurations {', '.join(missing)} are "
                            "not in this reconfiguration map (add them under 'configurations')")
    mapping.resolve(start)
    return LiveCore(start_config=start, supervisor=supervisor, reconfiguration_map=mapping,
                    observer_settings=observer_settings, settings=settings, time_origin_ns=time_origin_ns)
