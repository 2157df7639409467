"""A small copy of a run's training checkpoint, to commit so that a run survives the machine.

    python -m latent_controller.resumable runs/humanoid/latest.pt checkpoints/in_progress/humanoid.pt
    python -m latent_controller.train --out runs/humanoid --resume-from checkpoints/in_progress/humanoid.pt

Everything a run learns from is kept: networks, world model, fall-risk value, optimiser moments,
normalisers, curriculum, RNG states and the newest part of the replay buffer. Weight matrices and
buffer arrays are stored in float16, optimiser moments in bfloat16; normaliser statistics and
scalars (optimiser step counts) keep their precision. The buffer is cut to its newest slots until the file fits ``--max-mb``.
``--drop-first-moments`` also leaves out the optimisers' first moments (Adam's ``exp_avg``: a memory of
~10 steps at beta1 0.9, restarted at zero on resume; the second moments, a ~1000-step memory, stay),
for a run whose networks alone outgrow the limit (e.g. one that keeps a weight average).
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path
from typing import Any

import torch

from latent_controller.controller import LatentController, atomic_save
from latent_controller.file_checks import BadFileError, cli_main

_KEEP_PRECISION = ("mean", "var", "count", "std")


def _half(obj: Any, key: str = "", optimiser: bool = False) -> Any:
    """float32 arrays -> float16, optimiser moments -> bfloat16 (float16 would flush Adam's tiny
    second moments to zero, and a zero there turns the next step into a huge one)."""
    if isinstance(obj, torch.Tensor):
        if obj.dtype == torch.float32 and obj.dim() > 0 and not key.endswith(_KEEP_PRECISION):
            return obj.bfloat16() if optimiser else obj.half()
        return obj
    if isinstance(obj, dict):
        return {k: _half(v, str(k), optimiser or str(k).startswith("opt")) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_half(v, key, optimiser) for v in obj]
    return obj


def drop_first_moments(data: dict[str, Any]) -> int:
    """Remove ``exp_avg`` from every optimiser state of a training checkpoint (in place); returns how
    many tensors went. ``Trainer.load`` restarts them at zero."""
    n = 0
    for key, opt in data["training"].items():
        if key.startswith("opt") and isinstance(opt, dict):
            for st in opt.get("state", {}).values():
                n += st.pop("exp_avg", None) is not None
    return n


def trim_buffer(buf: dict[str, Any], slots: int) -> dict[str, Any]:
    """The newest ``slots`` slots of a buffer state dict, oldest first (slot 0 on)."""
    cap = int(buf["linked"].shape[0])
    size, ptr = int(buf["size"]), int(buf["ptr"])
    n = min(slots, size)
    idx = (ptr - n + torch.arange(n)) % cap
    out = {k: v[idx] for k, v in buf.items() if isinstance(v, torch.Tensor)}
    out.update(ptr=n % cap, size=n, total_transitions=int(buf["total_transitions"]))
    return out


def _serialize(obj: Any) -> bytes:
    f = io.BytesIO()
    torch.save(obj, f)
    return f.getvalue()


def compact(src: str | Path, dst: str | Path, max_mb: float = 20.0, first_moments: bool = True) -> dict[str, float]:
    """Write the compact copy of ``src`` to ``dst``; returns its size and the buffer slots kept
    (``first_moments`` False: without the optimisers' first moments, see the module's doc)."""
    data = LatentController.read_checkpoint(src, training=True)[0]  # a bad file: one line, nothing written
    data = _half(data)
    if not first_moments:
        drop_first_moments(data)
    buf = data["training"].get("buffer")
    slots = 0
    if buf is not None:
        data["training"]["buffer"] = None
        room = max_mb * 1e6 - len(_serialize(data))
        per_slot = sum(v[0].numel() * v.element_size() for v in buf.values() if isinstance(v, torch.Tensor))
        slots = max(0, int(room * 0.98 / per_slot))
        data["training"]["buffer"] = trim_buffer(buf, slots) if slots > 0 else None
    blob = _serialize(data)
    size = len(blob) / 1e6
    if size > max_mb:  # checked before anything is written: a copy already at dst stays as it was
        hint = " (--drop-first-moments leaves out half of the optimisers' moments)" if first_moments else ""
        raise ValueError(f"--max-mb {max_mb:g}: the copy of {src} would be {size:.1f} MB even with "
                         f"{'no' if slots == 0 else slots} buffer slots; nothing written{hint}")
    atomic_save(blob, dst)
    return {"mb": size, "buffer_slots": float(min(slots, int(buf["size"])) if buf is not None else 0)}


@cli_main
def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m latent_controller.resumable", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("src", help="a training checkpoint (RUN/latest.pt)")
    p.add_argument("dst", help="the compact copy to commit")
    p.add_argument("--max-mb", type=float, default=20.0, help="size limit of the copy (default 20)")
    p.add_argument("--drop-first-moments", action="store_true",
                   help="leave out the optimisers' first moments (restarted at zero on resume)")
    args = p.parse_args(argv)
    try:
        r = compact(args.src, args.dst, args.max_mb, first_moments=not args.drop_first_moments)
    except BadFileError:
        raise  # cli_main's one line naming the file
    except ValueError as e:  # --max-mb too small
        p.error(str(e))
    print(f"wrote {args.dst}: {r['mb']:.1f} MB, {int(r['buffer_slots'])} buffer slots")


if __name__ == "__main__":
    main()
