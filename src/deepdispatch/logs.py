"""Logging for library code and workflow scripts."""

from __future__ import annotations

import logging
import sys
from contextlib import contextmanager

__all__ = ["script_logging"]

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


@contextmanager
def script_logging(snakemake=None, level: int = logging.INFO):
    """Send the ``deepdispatch`` loggers (and warnings) to the rule's log file and stderr.

    Exceptions are logged with their traceback before they propagate. On exit the root
    logger's handlers and level come back.

    Parameters
    ----------
    snakemake : object, optional
        The script's ``snakemake`` object; its first ``log`` file (if any) gets the log,
        rewritten. None logs to stderr only.
    level : int, default logging.INFO
        Level of the root logger within the block.

    Yields
    ------
    logging.Logger
        The ``deepdispatch`` logger.

    Examples
    --------
    Usage in a workflow script::

        with script_logging(snakemake):
            ...
    """
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    log_files = list(getattr(snakemake, "log", []) or []) if snakemake is not None else []
    if log_files:
        handlers.append(logging.FileHandler(log_files[0], mode="w"))
    root = logging.getLogger()
    old_level, old_handlers = root.level, root.handlers[:]
    root.handlers = []
    for h in handlers:
        h.setFormatter(logging.Formatter(FORMAT))
        root.addHandler(h)
    root.setLevel(level)
    logging.captureWarnings(True)
    try:
        yield logging.getLogger("deepdispatch")
    except Exception:
        logging.getLogger("deepdispatch").exception("script failed")
        raise
    finally:
        for h in handlers:
            h.flush()
            if isinstance(h, logging.FileHandler):
                h.close()
        root.handlers = old_handlers
        root.setLevel(old_level)
        logging.captureWarnings(False)
