"""Progress bars (tqdm) for everything that can take more than a couple of seconds.

Every long-running function takes `progress: bool | None`: True draws a bar, False never does,
None (the default) draws one only when stderr is a terminal and no CI variable is set, so pipes,
log files, CI and the tests stay quiet.
"""

from __future__ import annotations

import os
import sys
from typing import Any


def enabled(progress: bool | None) -> bool:
    """progress as asked; None = on a terminal (stderr) outside CI."""
    if progress is not None:
        return bool(progress)
    return sys.stderr.isatty() and not os.environ.get("CI")


class _Quiet:
    """The part of tqdm's interface the callers use, doing nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> "_Quiet":
        return self

    def __exit__(self, *exc: Any) -> None:
        pass


def bar(total: int | None, desc: str, *, progress: bool | None = None, unit: str = "it") -> Any:
    """A tqdm bar on stderr (closed on exit; use as a context manager), or a no-op when disabled."""
    if not enabled(progress):
        return _Quiet()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr)
