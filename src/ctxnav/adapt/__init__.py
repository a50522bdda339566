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
from ctxnav.adapt.mapek import (
    Decision,
    ExecutedAdaptation,
    Metacontroller,
    MetacontrollerSettings,
    SafetyPredictor,
    Violation,
)
from ctxnav.adapt.systems import (
    HindsightRun,
    RandomDesigns,
    make_supervisor,
    oracle_choice,
    parse_system,
    start_config,
    system_label,
)

__all__ = [
    "NFR",
    "PERFORMANCE",
    "SAFETY",
    "AdaptError",
    "Decision",
    "ExecutedAdaptation",
    "Function",
    "FunctionDesign",
    "FunctionGrounding",
    "GroundingStatus",
    "HindsightRun",
    "KnowledgeBase",
    "Metacontroller",
    "MetacontrollerSettings",
    "Objective",
    "QualityAttribute",
    "RandomDesigns",
    "SafetyPredictor",
    "Violation",
    "load_knowledge",
    "make_supervisor",
    "oracle_choice",
    "parse_system",
    "read_estimates",
    "start_config",
    "system_label",
]
