"""Export a trained controller for shipping: ``python -m latent_controller.export RUN_DIR DST``.

Reads ``RUN_DIR/latest.pt`` (controller + training state; ``--checkpoint best.pt`` takes the
controller kept by the in-MuJoCo probe instead), keeps only the controller, stores the
network weights in float16 (``--no-half`` keeps float32; normalisation statistics always stay
float32) and records its provenance: iterations, environment steps, training wall-clock, the
run's config and the commands given with ``--command`` (repeatable, in order). Loading casts
the weights back to float32 (``LatentController.load``).

A shipped file re-exported (``python -m latent_controller.export latent_controller/pretrained
DST --checkpoint ostrich.pt --max-goal-turn 1.5 --command ...``: a new run-time setting, no
training) keeps its provenance; the commands given are appended to the ones it records.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from latent_controller.controller import LatentController, atomic_save, check_max_goal_turn, max_goal_turn_arg
from latent_controller.file_checks import BadFileError, cli_main


def export(run_dir: str | Path, dst: str | Path, half: bool = True, commands: list[str] | None = None,
           checkpoint: str = "latest.pt", max_goal_turn: float | None = None) -> dict:
    """Write the shipped checkpoint ``dst`` from ``run_dir/checkpoint``; returns its provenance.
    ``max_goal_turn`` (rad) sets the shipped controller's goal-turn bound (None: the run's)."""
    if Path(run_dir).is_file():  # a checkpoint given where its run folder belongs
        raise BadFileError(run_dir, f"a file, not a run folder (pass the folder that holds {checkpoint})")
    src = Path(run_dir) / checkpoint
    data = LatentController.read_checkpoint(src)[0]  # validates before anything is written
    training = data.pop("training", None) or {}
    if not training:  # best.pt records where in the run it was taken
        training = {k: data.pop(k) for k in ("iteration", "env_steps", "elapsed_s") if k in data}
    probe = data.pop("probe", None)
    shipped = data.pop("provenance", None)
    if max_goal_turn is not None:
        data["max_goal_turn"] = check_max_goal_turn(max_goal_turn)
    if half:
        norm_keys = ("state_norm.", "goal_norm.")
        data["networks"] = {
            k: (v.half() if v.is_floating_point() and not k.startswith(norm_keys) and not k.endswith(("mean", "var", "std", "count")) else v)
            for k, v in data["networks"].items()
        }
    # the tensors say it: a shipped file's float16 weights stay float16 under --no-half
    dtype = "float16" if any(v.dtype == torch.float16 for v in data["networks"].values()) else "float32"
    if shipped:  # a shipped file again: what trained it stays on record
        provenance = {**shipped, "commands": list(shipped.get("commands", [])) + list(commands or []),
                      "weights_dtype": dtype}
    else:
        provenance = {
            "iterations": int(training.get("iteration", 0)),
            "env_steps": int(training.get("env_steps", 0)),
            "train_wall_clock_s": float(training.get("elapsed_s", 0.0)),
            "commands": list(commands or []),
            "weights_dtype": dtype,
            "source": checkpoint,
        }
        if probe:
            provenance["probe"] = probe
    data["provenance"] = provenance
    atomic_save(data, dst)
    return provenance


@cli_main
def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m latent_controller.export", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="training output folder (holds latest.pt), or the folder of a shipped file to re-export")
    p.add_argument("dst", help="shipped checkpoint, e.g. latent_controller/pretrained/chimanoid.pt")
    p.add_argument("--no-half", action="store_true", help="keep float32 weights")
    p.add_argument("--checkpoint", default="latest.pt", help="which checkpoint of the run: latest.pt (default) or best.pt")
    p.add_argument("--max-goal-turn", type=max_goal_turn_arg, default=None,
                   help="rad: bound the goal turn the shipped controller is shown (LatentController.set_max_goal_turn; "
                        "default: the run's, i.e. off)")
    p.add_argument("--command", action="append", default=[], help="a training command to record (repeatable)")
    args = p.parse_args(argv)
    prov = export(args.run_dir, args.dst, half=not args.no_half, commands=args.command, checkpoint=args.checkpoint,
                  max_goal_turn=args.max_goal_turn)
    size = Path(args.dst).stat().st_size / 1e6
    print(f"wrote {args.dst} ({size:.1f} MB): {prov['iterations']} iterations, {prov['env_steps']} env steps, "
          f"{prov['train_wall_clock_s'] / 3600:.2f} h of training")


if __name__ == "__main__":
    main()
