"""Replay every plan through the dynamics; fail when one disagrees by a cent or more."""

from deepdispatch.evaluate import ReplayCheckError, failed_replays, replay_check
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    check = replay_check(snakemake.params.runs)
    check.to_csv(snakemake.output[0], index=False)
    msg = failed_replays(check)
    if msg:
        raise ReplayCheckError(msg)
    log.info("all %d plans replay to their profit within a cent", len(check))
