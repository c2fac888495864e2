"""The size table of a bake: each file's bytes on disk and, for textures, on the GPU."""

from __future__ import annotations

from pathlib import Path

__all__ = ["size_rows", "size_table"]


def size_rows(out_dir, manifest: dict) -> list[tuple[str, int, int | None]]:
    """``(file, bytes on disk, bytes on the GPU or None)`` of every file of the bake in
    ``out_dir``, sorted by path; the GPU bytes are the texels as uploaded (a KTX2 file: all
    its levels; a ``.bin`` file: its level)."""
    root = Path(out_dir)
    gpu = {e["bin"]: int(e["gpu_bytes"]) for e in manifest["files"].values() if e.get("bin")}
    gpu.update({name: int(info["gpu_bytes"]) for name, info in (manifest.get("ktx2") or {}).items()})
    rows = []
    for p in sorted(q for q in root.rglob("*") if q.is_file() and not q.name.startswith(".")):
        rel = p.relative_to(root).as_posix()
        rows.append((rel, p.stat().st_size, gpu.get(rel)))
    return rows


def size_table(out_dir, manifest: dict) -> list[str]:
    """The lines ``micropatterns bake`` prints: the rows of :func:`size_rows`, then the totals
    (on the GPU: each texture once, whichever file it is read from)."""
    rows = size_rows(out_dir, manifest)
    lines = [f"{'disk bytes':>12}  {'GPU bytes':>12}  file"]
    for name, disk, gpu in rows:
        lines.append(f"{disk:>12,d}  {'-' if gpu is None else format(gpu, ',d'):>12}  {name}")
    total_gpu = sum(int(e["gpu_bytes"]) for e in manifest["files"].values())
    lines.append(f"{sum(r[1] for r in rows):>12,d}  {total_gpu:>12,d}  in all ({len(rows)} files; "
                 "GPU: each texture once)")
    return lines
