"""Parquet files that grow row by row, split as lerobot splits them: ``chunk-NNN/file-MMM.parquet``."""

from __future__ import annotations

from pathlib import Path

from olaf.data.lerobot.format import CHUNKS_SIZE, pyarrow_modules


class ParquetFiles:
    """Rows appended to ``chunk-NNN/file-MMM.parquet`` files under ``template``, a new file once the
    current one holds ``max_mb``. Rows are buffered into row groups of about ``group_rows`` rows, so
    the writer's per-row-group metadata stays small and is bounded by the file size."""

    def __init__(self, root: Path, template: str, schema, max_mb: float, group_rows: int = 4096) -> None:
        self.root, self.template, self.schema, self.max_mb = root, template, schema, max_mb
        self.group_rows = group_rows
        self.chunk = self.file = 0
        self.writer = None
        self.bytes = 0  # in the current file, buffered rows included
        self.buffer: list = []

    def write(self, table) -> tuple[int, int]:
        """Queue ``table``; returns the (chunk, file) it will be in."""
        if self.bytes and self.bytes / 2 ** 20 >= self.max_mb:
            self._flush()
            self._close_file()
            self.chunk, self.file = (self.chunk + 1, 0) if self.file == CHUNKS_SIZE - 1 else (self.chunk, self.file + 1)
            self.bytes = 0
        self.buffer.append(table)
        self.bytes += table.nbytes
        if sum(t.num_rows for t in self.buffer) >= self.group_rows:
            self._flush()
        return self.chunk, self.file

    def _flush(self) -> None:
        if not self.buffer:
            return
        pa, pq = pyarrow_modules()
        if self.writer is None:
            path = self.root / self.template.format(chunk_index=self.chunk, file_index=self.file)
            path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = pq.ParquetWriter(path, self.schema, compression="snappy")
        self.writer.write_table(pa.concat_tables(self.buffer), row_group_size=10 ** 9)
        self.buffer = []

    def _close_file(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None

    def close(self) -> None:
        self._flush()
        self._close_file()
