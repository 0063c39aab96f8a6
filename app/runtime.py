"""What a long-running process (serve, a web process, a worker) does once its start-up is over."""

from __future__ import annotations

import gc


def freeze_heap() -> None:
    """Keep what start-up built (modules, the app, its templates) out of every later garbage collection:
    a full collection walks it all, about 100 ms here, and a page rendered meanwhile waited for it."""
    gc.collect()
    gc.freeze()
