"""ctxnav: context-based, self-adaptive navigation of ground mobile robots.

Subpackages, in the one direction imports go: ``world`` (maps, scenarios) → ``sim`` (simulator) → ``nav``
(costmaps, planners, mission runner) → ``observe`` (safety, performance, narrowness, obstacle density) →
``data`` (runs, campaigns, dataset, analysis) → ``models`` (quality models) → ``adapt`` (MAPE-K
metacontroller) → ``experiments`` (the paper's experiment and its reproduction).
"""

__version__ = "0.1.0"

from pathlib import Path as _Path

from ctxnav import jitcache as _jitcache

# before any kernel is compiled: a cache keyed by these sources never serves a stale callee
_jitcache.configure(_Path(__file__).parent, __version__)
