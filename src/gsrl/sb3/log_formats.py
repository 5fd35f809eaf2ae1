"""SB3 logger output formats that continue an existing run directory (``gsrl train --resume``).

- :class:`ContinuedCSVOutputFormat`: keeps the first ``keep_rows`` rows of ``progress.csv``
  (the rows written up to the checkpoint), drops the rest (written after it, before the crash)
  and appends from there, so the file has one row per dump with no duplicates and no gaps;
- :func:`continued_tensorboard`: a TensorBoard writer with ``purge_step`` at the checkpoint's
  step, so TensorBoard hides the events that the interrupted run wrote after it.
"""

from __future__ import annotations

from pathlib import Path

from stable_baselines3.common.logger import CSVOutputFormat, Logger, TensorBoardOutputFormat
from torch.utils.tensorboard import SummaryWriter

__all__ = ["ContinuedCSVOutputFormat", "continued_logger", "count_csv_rows"]


def count_csv_rows(path: Path) -> int:
    """Data rows (lines after the header) of a CSV file SB3 wrote; 0 if it does not exist."""
    if not path.is_file():
        return 0
    with path.open() as f:
        return max(sum(1 for _ in f) - 1, 0)


class ContinuedCSVOutputFormat(CSVOutputFormat):
    """SB3's CSV writer, opened on an existing file whose header gives the known keys.

    :param filename: the run's ``progress.csv``
    :param keep_rows: data rows to keep (everything after them is removed)
    """

    def __init__(self, filename: str, keep_rows: int):
        path = Path(filename)
        lines = path.read_text().splitlines(keepends=True) if path.is_file() else []
        self.file = path.open("w+")
        self.separator = ","
        self.quotechar = '"'
        self.keys: list[str] = []
        if lines:
            self.keys = lines[0].rstrip("\n").split(self.separator)
            self.file.writelines(lines[: 1 + keep_rows])
            self.file.flush()


class _PurgingTensorBoardOutputFormat(TensorBoardOutputFormat):
    def __init__(self, folder: str, purge_step: int):
        self.writer = SummaryWriter(log_dir=folder, purge_step=purge_step)
        self._is_closed = False


def continued_logger(folder: Path, keep_rows: int, purge_step: int,
                     pending: Logger | None = None) -> Logger:
    """The ``csv`` + ``tensorboard`` logger of :func:`gsrl.train.train`, continuing a run.

    :param pending: a logger holding the means accumulated before the checkpoint and not yet
        dumped (restored into it by :func:`gsrl.run_state.restore_run`); they carry over
    """
    formats = [ContinuedCSVOutputFormat(str(folder / "progress.csv"), keep_rows),
               _PurgingTensorBoardOutputFormat(str(folder), purge_step)]
    logger = Logger(folder=str(folder), output_formats=formats)
    if pending is not None:
        logger.name_to_value.update(pending.name_to_value)
        logger.name_to_count.update(pending.name_to_count)
        logger.name_to_excluded.update(pending.name_to_excluded)
    return logger
