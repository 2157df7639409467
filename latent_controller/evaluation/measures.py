"""Each measure of a controller, as a function of an env and a ``policy(obs) -> excitations``: speed
tracking, facing and turning, robustness to goal switches (fall rate), energy and gait, runtime
target posture, the latent space (random unit latents through ``decode``) and throughput. Every number comes from a
:class:`~latent_controller.evaluation.runner.Trace` of the real simulator, never from a world model.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Sequence

import numpy as np

from freemusco_envs.energy import measured_cost_of_transport
from latent_controller import gait
from latent_controller.evaluation.config import EvalConfig
from latent_controller.evaluation.runner import Decode, Policy, Runner, Trace, to_action, wrap_angle


def window_speeds(tr: Trace, seconds: float) -> dict[str, float]:
    """Displacement-based and mean instantaneous horizontal root speed over the last ``seconds``."""
    if len(tr) < 2:
        return {"speed_disp": float("nan"), "speed_inst": float("nan"), "travel_dir": float("nan"),
                "distance": 0.0, "window_s": 0.0}
    w = tr.window(seconds)
    xy = tr.arr("xy")
    i0 = max(w.start - 1, 0)
    disp = xy[w.stop - 1] - xy[i0]
    t = (w.stop - 1 - i0) * tr.dt
    dist = float(np.linalg.norm(disp))
    return {
        "speed_disp": dist / t if t > 0 else float("nan"),
        "speed_inst": float(np.mean(tr.arr("speed")[w])),
        "travel_dir": float(math.atan2(disp[1], disp[0])),
        "distance": dist,
        "window_s": t,
    }


def measure_speed_tracking(env, policy: Policy, speeds: Sequence[float], cfg: EvalConfig, seed: int = 0,
                           energy: float | None = None, progress=None) -> dict:
    """Straight runs at each commanded speed: stand ``settle_s``, then ``track_s`` at the speed
    along the initial heading; achieved speed over the last ``track_window_s``.

    ``achieved`` is displacement / time of the root xy over the window (used for the error);
    ``achieved_inst`` the mean instantaneous root speed. A fall counts as an error equal to the
    commanded speed.
    """
    r = Runner(env, policy)
    rows = []
    for i, v in enumerate(speeds):
        r.reset(seed + i)
        settled = r.run(r.steps(cfg.settle_s))
        goal = {"speed": float(v), "direction": r.yaw0}
        if energy is not None:
            goal["energy"] = float(energy)
        r.set_goal(**goal)
        tr = r.trace()
        ok = settled and r.run(r.steps(cfg.track_s), tr)
        fell = (not ok) or tr.fell
        ws = window_speeds(tr, cfg.track_window_s)
        err = abs(v - ws["speed_disp"]) if not fell and math.isfinite(ws["speed_disp"]) else float(v)
        rows.append({
            "target": float(v), "achieved": ws["speed_disp"], "achieved_inst": ws["speed_inst"],
            "abs_error": err, "travel_dir_error_deg": math.degrees(abs(float(wrap_angle(ws["travel_dir"] - r.yaw0))))
            if ws["distance"] > 0.05 else float("nan"),
            "fell": bool(fell), "time_s": len(tr) * tr.dt,
        })
        if progress is not None:
            progress.update(1)
    in_range = [row["abs_error"] for row in rows if 0.5 - 1e-9 <= row["target"] <= 3.0 + 1e-9]
    return {
        "per_speed": rows,
        "mean_abs_error": float(np.mean([row["abs_error"] for row in rows])) if rows else float("nan"),
        "mean_abs_error_0.5_3.0": float(np.mean(in_range)) if in_range else float("nan"),
        "falls": int(sum(row["fell"] for row in rows)),
        "energy_goal": energy,
        "settle_s": cfg.settle_s, "track_s": cfg.track_s, "window_s": cfg.track_window_s,
    }


def _turn_time(facing: np.ndarray, target: float, dt: float, tol_deg: float, hold_s: float) -> float:
    """Seconds until the facing enters ``tol_deg`` of ``target`` and stays there ``hold_s`` (or to
    the end of the record); NaN if never."""
    inside = np.abs(wrap_angle(facing - target)) <= math.radians(tol_deg)
    hold = max(1, int(round(hold_s / dt)))
    for i in np.flatnonzero(inside):
        j = min(i + hold, inside.size)
        if inside[i:j].all():
            return float((i + 1) * dt)
    return float("nan")


def measure_direction(env, policy: Policy, cfg: EvalConfig, seed: int = 0, progress=None) -> dict:
    """Steady facing error while walking straight at ``facing_speed`` and the time to turn by each
    of ``turn_angles_deg`` (goal direction switched after ``facing_walk_s`` of straight walking)."""
    r = Runner(env, policy)
    out: dict[str, Any] = {"speed": cfg.facing_speed, "tolerance_deg": cfg.turn_tolerance_deg,
                           "hold_s": cfg.turn_hold_s, "timeout_s": cfg.turn_timeout_s, "turns": {}, "traces": {}}
    for k, angle in enumerate(cfg.turn_angles_deg):
        r.reset(seed + k)
        settled = r.run(r.steps(cfg.settle_s))
        r.set_goal(speed=cfg.facing_speed, direction=r.yaw0)
        tr = r.trace()
        ok = settled and r.run(r.steps(cfg.facing_walk_s + (cfg.facing_window_s if k == 0 else 0.0)), tr)
        if k == 0:
            if ok and len(tr):
                w = tr.window(cfg.facing_window_s)
                e = wrap_angle(tr.arr("facing")[w] - r.yaw0)
                out["steady_facing_error_deg"] = math.degrees(float(np.mean(np.abs(e))))
                out["steady_facing_bias_deg"] = math.degrees(float(math.atan2(np.mean(np.sin(e)), np.mean(np.cos(e)))))
            else:
                out["steady_facing_error_deg"] = float("nan")
                out["steady_facing_bias_deg"] = float("nan")
            out["steady_fell"] = not ok
        n_before = len(tr)
        turn: dict[str, Any] = {"fell": not ok, "time_s": float("nan")}
        if ok:
            target = float(wrap_angle(r.yaw0 + math.radians(angle)))
            r.set_goal(speed=cfg.facing_speed, direction=target)
            ok = r.run(r.steps(cfg.turn_timeout_s), tr)
            after = tr.arr("facing")[n_before:]
            turn["time_s"] = _turn_time(after, target, tr.dt, cfg.turn_tolerance_deg, cfg.turn_hold_s)
            turn["fell"] = not ok
            turn["final_error_deg"] = math.degrees(abs(float(wrap_angle(after[-1] - target)))) if after.size else float("nan")
        out["turns"][f"{angle:g}"] = turn
        out["traces"][f"{angle:g}"] = {"dt": tr.dt, "switch_step": n_before, "yaw0": r.yaw0,
                                       "facing": tr.arr("facing").tolist(), "goal": tr.arr("goal_dir").tolist()}
        if progress is not None:
            progress.update(1)
    out.setdefault("steady_facing_error_deg", float("nan"))
    return out


def measure_robustness(env, policy: Policy, cfg: EvalConfig, speed_max: float, seed: int = 0,
                       progress=None) -> dict:
    """Fall rate over ``robust_episodes`` episodes of ``robust_episode_s`` with random goals (speed
    in [0, speed_max], any direction, energy over its goal range) switched every
    ``robust_switch_s`` seconds."""
    r = Runner(env, policy)
    rng = np.random.default_rng(seed)
    e_lo, e_hi = r.u.goal_ranges["energy"]
    rows, hand_steps, steps_total = [], 0, 0
    for ep in range(cfg.robust_episodes):
        r.reset(seed + ep)
        n = r.steps(cfg.robust_episode_s)
        schedule, k = {}, 0
        while k < n:
            schedule[k] = {"speed": float(rng.uniform(0.0, speed_max)), "direction": float(rng.uniform(-math.pi, math.pi)),
                           "energy": float(rng.uniform(e_lo, e_hi))}
            k += r.steps(float(rng.uniform(*cfg.robust_switch_s)))
        tr = r.trace()
        ok = r.run(n, tr, schedule)
        c = tr.arr("contacts")
        hands = gait.classify_effectors(tr.names)["hands"]
        if c.size and hands:
            hand_steps += int(c[:, hands].any(1).sum())
        steps_total += len(tr)
        rows.append({"fell": not ok, "fallen": tr.fallen, "unstable": tr.unstable, "time_s": len(tr) * tr.dt,
                     "goal_switches": len(schedule), "last_goal": _last_goal(r, tr, schedule)})
        if progress is not None:
            progress.update(1)
    falls = sum(row["fell"] for row in rows)
    return {
        "episodes": len(rows), "falls": int(falls), "fall_rate": falls / len(rows) if rows else float("nan"),
        "episode_s": cfg.robust_episode_s, "switch_s": list(cfg.robust_switch_s), "speed_max": speed_max,
        "hand_weight_fraction": hand_steps / steps_total if steps_total else float("nan"),
        "per_episode": rows,
    }


def _last_goal(r: Runner, tr, schedule: dict[int, dict]) -> dict[str, float]:
    """The goal in force at the end of a scheduled rollout: its speed and energy, the turn it asked
    (travel direction against the facing at its switch, degrees) and the seconds it had been in force."""
    k = max(step for step in schedule if step < max(len(tr), 1))
    g = schedule[k]
    facing = tr.arr("facing")
    heading = r.yaw0 if k == 0 or facing.size < k else float(facing[k - 1])
    return {"speed": g["speed"], "energy": g["energy"], "turn_deg": math.degrees(abs(float(wrap_angle(g["direction"] - heading)))),
            "after_switch_s": (len(tr) - k) * tr.dt}


def settled_walk(r: Runner, seed: int, settle_s: float, walk_s: float, window_s: float, **goal: Any) -> dict[str, Any]:
    """Reset with ``seed``, stand ``settle_s``, then ask ``goal`` along the start heading for ``walk_s``:
    ``ok`` (no fall), the ``trace``, its last ``window_s`` (``window``), the window's speeds (``ws``,
    :func:`window_speeds`), metabolic ``rates`` and ``(gross, net)`` cost of transport."""
    r.reset(seed)
    settled = r.run(r.steps(settle_s))
    r.set_goal(direction=r.yaw0, **goal)
    tr = r.trace()
    ok = settled and r.run(r.steps(walk_s), tr)
    w = tr.window(window_s)
    ws = window_speeds(tr, window_s)
    rates = tr.arr("energy")[w]
    return {"ok": ok, "trace": tr, "window": w, "ws": ws, "rates": rates,
            "cot": measured_cost_of_transport(rates, tr.dt, ws["distance"])}


def root_sway(up: np.ndarray, height: np.ndarray) -> dict[str, float]:
    """How the root moves within a walk: its tilt from vertical (mean and std, degrees; ``up`` is
    the z of its z axis) and its vertical bob (std of its height, m). A per-step uprightness term
    holds the root still; an averaged one lets it sway within the stride (the L_up ablation)."""
    if up.size == 0:
        return {"root_tilt_deg": float("nan"), "root_tilt_std_deg": float("nan"), "root_bob_m": float("nan")}
    tilt = np.degrees(np.arccos(np.clip(up, -1.0, 1.0)))
    return {"root_tilt_deg": float(tilt.mean()), "root_tilt_std_deg": float(tilt.std()), "root_bob_m": float(height.std())}


def measure_energy_gait(env, policy: Policy, cfg: EvalConfig, seed: int = 0, progress=None) -> dict:
    """At each of ``gait_speeds`` with a low and a high energy goal: measured metabolic rate, cost
    of transport and gait measures over the last ``gait_window_s`` of ``gait_s``."""
    r = Runner(env, policy)
    ranges = r.u.goal_ranges
    levels = cfg.energy_levels or tuple(ranges["energy"])
    vmax = ranges["speed"][1]
    conds, traces = [], {}
    i = 0
    for v in cfg.gait_speeds:
        for label, e in zip(("low", "high"), levels):
            v_cmd = min(float(v), vmax)
            walk = settled_walk(r, seed + i, cfg.settle_s, cfg.gait_s, cfg.gait_window_s, speed=v_cmd, energy=float(e))
            i += 1
            ok, tr, w, ws, rates = (walk[k] for k in ("ok", "trace", "window", "ws", "rates"))
            gross, net = walk["cot"]
            g = gait.gait_summary(tr.arr("contacts")[w], tr.names, tr.dt, speed=ws["speed_disp"],
                                  foot_positions=tr.arr("effector_pos")[w], min_steps=cfg.contact_min_steps)
            key = f"v{v_cmd:g}_{label}"
            conds.append({
                "key": key, "speed_goal": v_cmd, "energy_level": label, "energy_goal": float(e),
                "fell": not ok, "achieved_speed": ws["speed_disp"], "achieved_speed_inst": ws["speed_inst"],
                "metabolic_rate_wkg": float(np.nanmean(rates)) if rates.size else float("nan"),
                "cost_of_transport_jkgm": gross, "net_cost_of_transport_jkgm": net, "gait": g,
                **root_sway(tr.arr("up")[w], tr.arr("height")[w]),
            })
            traces[key] = {"dt": tr.dt, "names": tr.names, "contacts": tr.arr("contacts")[w]}
            if progress is not None:
                progress.update(1)
    monotone = {}
    for v in cfg.gait_speeds:
        v_cmd = min(float(v), vmax)
        lo = next(c for c in conds if c["speed_goal"] == v_cmd and c["energy_level"] == "low")
        hi = next(c for c in conds if c["speed_goal"] == v_cmd and c["energy_level"] == "high")
        # a fall in either condition makes the comparison meaningless: counted as not monotone
        monotone[f"{v_cmd:g}"] = bool(not lo["fell"] and not hi["fell"]
                                      and hi["metabolic_rate_wkg"] > lo["metabolic_rate_wkg"])
    return {"energy_levels": list(levels), "window_s": cfg.gait_window_s, "effectors": list(r.names), "conditions": conds,
            "energy_monotone": monotone, "_traces": traces}


def spread(values: Sequence[float]) -> dict[str, float]:
    """Mean, min and max of the finite ``values`` (NaN when there are none)."""
    v = [x for x in values if math.isfinite(x)]
    return {"mean": float(np.mean(v)), "min": float(np.min(v)), "max": float(np.max(v))} if v else \
        {"mean": float("nan"), "min": float("nan"), "max": float("nan")}


def _held_angles(r: Runner, goal: dict, qadr: np.ndarray, cfg: EvalConfig, seed: int) -> dict:
    """Stand ``settle_s`` at the rest pose, then ask ``goal`` (along the initial heading) for
    ``posture_s``: the pose joints' mean angles over the last ``posture_window_s``, the achieved
    speed and whether it fell."""
    r.reset(seed)
    ok = r.run(r.steps(cfg.settle_s))
    r.set_goal(direction=r.yaw0, **goal)
    tr = r.trace()
    angles = []
    n = r.steps(cfg.posture_s)
    while ok and len(tr) < n:
        ok = r.run(1, tr)
        angles.append(r.u.data.qpos[qadr].copy())
    w = tr.window(cfg.posture_window_s)
    held = np.asarray(angles)[w] if angles else np.zeros((0, qadr.size))
    return {"fell": not ok, "angles": held.mean(0) if len(held) else np.full(qadr.size, np.nan),
            "speed": window_speeds(tr, cfg.posture_window_s)["speed_disp"]}


def measure_posture(env, policy: Policy, cfg: EvalConfig, conditions: dict[str, dict[str, float]],
                    seed: int = 0, progress=None) -> dict:
    """Runtime target posture: for each named condition (joint -> target angle; the other joints
    of the goal pose at rest) and each of ``posture_speeds``, ``posture_episodes`` episodes ask the
    posture and, from the same reset seed, the rest pose. Per condition: the targeted joints' held
    angles both ways, the error to the target both ways (mean |angle - target|, rad) and the
    response, the share of the asked change (target - rest) that the held angle realised, from
    the rest-goal episode's angle (1: reached, 0: ignored). Episodes that fell are left out of the
    means and counted in ``falls``."""
    r = Runner(env, policy)
    u = r.u
    joints = list(u.goal_ranges["pose"])
    index = {n: i for i, n in enumerate(joints)}
    qadr = np.array([u.model.joint(n).qposadr[0] for n in joints], dtype=int)
    rest = np.asarray(u.rest_pose, dtype=float)
    for name, targets in conditions.items():  # a bad joint or angle fails before anything runs
        try:
            u.goal_ranges_obj.make({"pose": targets}, u.rest_pose)
        except ValueError as e:
            raise ValueError(f"posture condition '{name}': {e}") from None
    rows = []
    for v in cfg.posture_speeds:
        for ep in range(cfg.posture_episodes):
            at_rest = _held_angles(r, {"speed": float(v)}, qadr, cfg, seed + ep)
            for name, targets in conditions.items():
                asked = _held_angles(r, {"speed": float(v), "pose": targets}, qadr, cfg, seed + ep)
                idx = [index[j] for j in targets]
                tgt = np.array([targets[j] for j in targets])
                change = tgt - rest[idx]
                rows.append({
                    "condition": name, "speed_goal": float(v), "episode": ep, "joints": list(targets),
                    "target": tgt.tolist(), "rest_pose": rest[idx].tolist(),
                    "held_asked": asked["angles"][idx].tolist(), "held_rest_goal": at_rest["angles"][idx].tolist(),
                    "fell": asked["fell"], "fell_rest_goal": at_rest["fell"],
                    "error_asked_rad": float(np.mean(np.abs(asked["angles"][idx] - tgt))),
                    "error_rest_goal_rad": float(np.mean(np.abs(at_rest["angles"][idx] - tgt))),
                    "response": float(np.mean((asked["angles"][idx] - at_rest["angles"][idx]) / np.where(
                        np.abs(change) > 1e-6, change, np.nan))),
                    "speed_asked": asked["speed"], "speed_rest_goal": at_rest["speed"],
                })
                if progress is not None:
                    progress.update(1)
    summary = []
    for name in conditions:
        for v in cfg.posture_speeds:
            eps = [x for x in rows if x["condition"] == name and x["speed_goal"] == float(v)]
            up = [x for x in eps if not x["fell"] and not x["fell_rest_goal"]]
            stat = lambda key: spread([x[key] for x in up])  # noqa: E731
            summary.append({"condition": name, "speed_goal": float(v), "episodes": len(eps),
                            "falls": int(sum(x["fell"] for x in eps)),
                            "falls_rest_goal": int(sum(x["fell_rest_goal"] for x in eps)),
                            "error_asked_rad": stat("error_asked_rad"), "error_rest_goal_rad": stat("error_rest_goal_rad"),
                            "response": stat("response"), "speed_asked": stat("speed_asked")})
    return {"conditions": {n: dict(t) for n, t in conditions.items()}, "speeds": list(cfg.posture_speeds),
            "settle_s": cfg.settle_s, "hold_s": cfg.posture_s, "window_s": cfg.posture_window_s,
            "summary": summary, "per_episode": rows}


def measure_latent_space(env, decode: Decode, state_dim: int, latent_dim: int, cfg: EvalConfig,
                         seed: int = 0, progress=None) -> dict:
    """Hold each of ``latent_n`` random unit latents for ``latent_hold_s`` from reset, acting with
    ``decode(state_features, z)``: fraction that stays up (no fall) and that moves (mean
    instantaneous root speed > ``latent_move_speed``)."""
    r = Runner(env, lambda obs: obs)
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(cfg.latent_n):
        z = rng.standard_normal(latent_dim)
        z = (z / np.linalg.norm(z)).astype(np.float32)
        r.reset(seed + i)
        tr = r.trace()
        ok = r.run(r.steps(cfg.latent_hold_s), tr, policy=lambda obs, z=z: decode(obs[:state_dim], z))
        sp = tr.arr("speed")
        mean_speed = float(sp.mean()) if sp.size else 0.0
        ws = window_speeds(tr, cfg.latent_hold_s)
        rows.append({"up": bool(ok), "mean_speed": mean_speed, "displacement_speed": ws["speed_disp"],
                     "moves": bool(mean_speed > cfg.latent_move_speed), "time_s": len(tr) * tr.dt})
        if progress is not None:
            progress.update(1)
    n = max(len(rows), 1)
    return {
        "n": len(rows), "hold_s": cfg.latent_hold_s, "move_speed": cfg.latent_move_speed,
        "fraction_up": sum(x["up"] for x in rows) / n,
        "fraction_moving": sum(x["moves"] for x in rows) / n,
        "fraction_up_and_moving": sum(x["up"] and x["moves"] for x in rows) / n,
        "per_latent": rows,
    }


def measure_throughput(env, policy: Policy, n_steps: int, seed: int = 0) -> dict:
    """Control steps per second with the policy in the loop (env.step + policy), one thread; also
    the env alone and the policy alone for reference."""
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    u = env.unwrapped
    nm = u.action_space.shape[0]
    obs, _ = u.reset(seed=seed, options={"goal": {"speed": 1.0}})
    t_pol = 0.0
    t0 = time.perf_counter()
    for _ in range(n_steps):
        t1 = time.perf_counter()
        a = to_action(policy(obs), nm)
        t_pol += time.perf_counter() - t1
        obs, _, term, _, _ = u.step(a)
        if term:
            obs, _ = u.reset()
    loop = time.perf_counter() - t0
    u.reset(seed=seed)
    a = np.full(nm, 0.05, np.float32)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        _, _, term, _, _ = u.step(a)
        if term:
            u.reset()
    env_only = time.perf_counter() - t0
    return {
        "steps": n_steps, "steps_per_s": n_steps / loop, "env_only_steps_per_s": n_steps / env_only,
        "policy_ms_per_step": 1e3 * t_pol / n_steps, "threads": 1,
    }
