"""The training loop's own checks as TensorBoard scalars, beside rsl_rl's, in the run's event directory.

    write_chunk(runner, row, time_to_walk_s)   # after each chunk's nominal check (`policies.training`)
    tensorboard --logdir outputs/train         # rsl_rl's Loss/, Train/, ... and s2r/ together

`row` is a history row of `policies.training` (or of phase 2 of `policies.adapt_train`);
each key of `CHUNK_TAGS` it holds becomes a scalar (`chunk_scalars`). The step is rsl_rl's
iteration, the index its own scalars of the chunk's last iteration and its `model_<it>.pt`
carry: the history row's `iteration` (iterations completed) less one. rsl_rl's writer
convention `<tag>/time` (step: training wall time [s], rounded down) is kept for
`TIME_TAGS`, so success is also plotted against the time it took; every event also
carries its wall-clock time. A run with periodic held-out checks (`policies.heldout_check`)
also gets their pooled success; they are measurements and never choose the checkpoint.

Writing consumes no random numbers and changes nothing the training reads: rsl_rl's
`OnPolicyRunner.learn` opens a new `SummaryWriter` on the run directory at every call
and leaves it open; `write_chunk` adds to it and flushes it (its own events and rsl_rl's
of the chunk reach the disk). A writer that is not TensorBoard's (`logger:` a W&B or
Neptune `LogWriter`, closed when `learn` returns) gets a `SummaryWriter` of ours on the
same directory; no writer (a non-zero rank of a multi-GPU run) means nothing is written.
"""

from __future__ import annotations

import math
import time

CHUNK_TAGS = {
    "success_rate": "s2r/nominal_success",
    "speed_cm_s": "s2r/nominal_speed_cm_s",
    "wall_time_s": "s2r/wall_time_s",
    "curriculum_level": "s2r/curriculum/level",
    "curriculum_factor": "s2r/curriculum/factor",
    "train_no_fall": "s2r/curriculum/train_no_fall",
    "heldout_success": "s2r/heldout_success",
    "joint_std": "s2r/exploration/joint_std",
    "swing_std": "s2r/exploration/swing_std",
    "stride_std": "s2r/exploration/stride_std",
}
"""History row key -> tag. Success and the chunk's training no-fall rate are in [0, 1]; speed [cm/s];
training wall time [s] (across resumes); the curriculum's level and width factor are those after the
chunk's update, which the next chunk trains at (`policies.training`); the exploration std of the
actor's actions after the chunk, in action units (`policies.exploration`)."""
TIME_TO_WALK_TAG = "s2r/time_to_walk_s"
"""Training wall time [s] at which nominal success first reached the bar; written once reached."""
TIME_TAGS = ("s2r/nominal_success", "s2r/nominal_speed_cm_s")


def chunk_scalars(row: dict, time_to_walk_s: float | None = None) -> dict[str, float]:
    """Tag -> value of the `CHUNK_TAGS` keys row holds (None values left out)."""
    out = {tag: float(row[key]) for key, tag in CHUNK_TAGS.items() if row.get(key) is not None}
    if time_to_walk_s is not None:
        out[TIME_TO_WALK_TAG] = float(time_to_walk_s)
    return out


def write_chunk(runner, row: dict, time_to_walk_s: float | None = None) -> None:
    """Write row's scalars (`chunk_scalars`) at the runner's iteration into its event directory."""
    logger = runner.logger
    if logger.writer is None or runner.current_learning_iteration is None:
        return
    from torch.utils.tensorboard import SummaryWriter

    step = int(runner.current_learning_iteration)
    scalars = chunk_scalars(row, time_to_walk_s)
    ours = not isinstance(logger.writer, SummaryWriter)
    writer = SummaryWriter(log_dir=logger.log_dir) if ours else logger.writer
    now = time.time()
    for tag, value in scalars.items():
        writer.add_scalar(tag, value, step, walltime=now)
    wall = row.get("wall_time_s")
    if wall is not None and math.isfinite(wall):
        for tag in TIME_TAGS:
            if tag in scalars:
                writer.add_scalar(f"{tag}/time", scalars[tag], int(wall), walltime=now)
    if ours:
        writer.close()
    else:
        writer.flush()
