"""Self-adaptation: the TOMASys-style knowledge base and the MAPE-K metacontroller after MROS."""

from ctxnav.adapt.errors import AdaptError
from ctxnav.adapt.knowledge import (
    NFR,
    PERFORMANCE,
    SAFETY,
    Function,
    FunctionDesign,
    FunctionGrounding,
    GroundingStatus,
    KnowledgeBase,
    Objective,
    QualityAttribute,
    load_knowledge,
    read_estimates,
)
from ctxnav.adapt.mapek import Adaptation, Decision, Metacontroller, MetacontrollerSettings, QualityModel, Violation
from ctxnav.adapt.systems import make_supervisor, parse_system, start_config, system_label

__all__ = [
    "NFR",
    "PERFORMANCE",
    "SAFETY",
    "AdaptError",
    "Adaptation",
    "Decision",
    "Function",
    "FunctionDesign",
    "FunctionGrounding",
    "GroundingStatus",
    "KnowledgeBase",
    "Metacontroller",
    "MetacontrollerSettings",
    "Objective",
    "QualityAttribute",
    "QualityModel",
    "Violation",
    "load_knowledge",
    "make_supervisor",
    "parse_system",
    "read_estimates",
    "start_config",
    "system_label",
]
