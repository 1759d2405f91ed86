"""Train a stable-baselines3 policy on an Aero 2 environment, then compare it with the classical law.

    pip install -e '.[rl]'
    python examples/train_sb3.py --task track --reference smoothed --algo PPO --timesteps 500000 --out runs/sb3_track

Trains on ``n_envs`` copies of the Gymnasium environment (``Aero2Track-v0`` etc.,
SB3's DummyVecEnv), saves ``OUT/model.zip``, then evaluates it with the twin's own runtime
and metrics (``controller.type: policy``, :func:`twin.envs.evaluate.evaluate_policy`) on
``--trials`` seeded trials beside the task's classical baseline (the tuned 3-STA of
scenarios/sta3_tracking.yaml) and prints one table; ``OUT/evaluation.json`` keeps every
metric. The saved model also runs in any scenario or compare file::

    controller: {type: policy, policy: runs/sb3_track/model.zip, algorithm: PPO, rate: 20.0}

and examples/compare_policy.yaml puts it beside the classical laws (aero2-twin compare).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.envs import task_spec  # noqa: E402 - importing twin.envs registers the ids
from twin.envs.evaluate import evaluate, evaluate_policy, summarize  # noqa: E402

IDS = {"track": "Aero2Track-v0", "hold": "Aero2Hold-v0", "recover": "Aero2Recover-v0"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", choices=sorted(IDS), default="track")
    ap.add_argument("--reference", choices=["square", "smoothed"], default="smoothed", help="track only")
    ap.add_argument("--algo", choices=["PPO", "SAC"], default="PPO")
    ap.add_argument("--timesteps", type=int, default=500_000)
    ap.add_argument("--n-envs", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2, help="torch threads")
    ap.add_argument("--observer", action="store_true", help="add the Luenberger estimate to the observation")
    ap.add_argument("--control-timestep", type=float, default=0.05,
                    help="s; 50 ms puts the discount horizon (1 / (1 - gamma) steps) at 5 s, the plant's timescale")
    ap.add_argument("--gamma", type=float, default=0.99)
    ap.add_argument("--log-std-init", type=float, default=-1.0, help="initial log std of the Gaussian policy")
    ap.add_argument("--out", type=Path, default=Path("runs/sb3_track"))
    args = ap.parse_args()
    try:
        import stable_baselines3 as sb3
        import torch
        from stable_baselines3.common.env_util import make_vec_env
    except ImportError:
        sys.exit("train_sb3.py needs stable-baselines3 and torch: pip install -e '.[rl]'")
    torch.set_num_threads(args.threads)
    options = {"reference": args.reference} if args.task == "track" else {}
    options.update(observer=args.observer, control_timestep=args.control_timestep)
    venv = make_vec_env(IDS[args.task], n_envs=args.n_envs, seed=args.seed, env_kwargs=options)
    algo = getattr(sb3, args.algo)
    if args.algo == "PPO":
        kwargs = dict(n_steps=512, batch_size=128, gae_lambda=0.95, gamma=args.gamma, learning_rate=3e-4,
                      ent_coef=0.0, policy_kwargs=dict(log_std_init=args.log_std_init))
    else:
        kwargs = dict(learning_starts=5000, batch_size=256, gamma=args.gamma, policy_kwargs=dict(net_arch=[64, 64]))
    model = algo("MlpPolicy", venv, seed=args.seed, verbose=0, device="cpu", **kwargs)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "model.zip"
    model.save(path)
    print(f"trained {args.algo} for {args.timesteps} steps in {train_s:.0f} s "
          f"({args.timesteps / train_s:.0f} steps/s); saved {path}")

    spec = task_spec(args.task, **options)
    results = {"learned": evaluate_policy(str(path), spec, trials=args.trials, seed=1000, algorithm=args.algo),
               "sta3 (tuned)": evaluate(spec, spec.scenario.controller.model_dump(mode="json"),
                                        trials=args.trials, seed=1000)}
    table = {label: summarize(m) for label, m in results.items()}
    print(f"\n{spec.name}: {args.trials} trials, RMSE after {spec.scenario.metrics.settle_window:g} s")
    print(f"{'controller':14} {'RMSE pitch':>10} {'RMSE yaw':>9} {'effort V':>9} {'sat. front':>10} "
          f"{'chat. front':>11}")
    for label, s in table.items():
        print(f"{label:14} {s['rmse_deg.pitch']:10.3f} {s['rmse_deg.yaw']:9.3f} {s['control_effort_pooled']:9.1f} "
              f"{s['saturation_fraction.front']:10.3f} {s['chattering.front']:11.1f}")
    print("(effort is the root of the sum of squared volts over the ticks: it grows with the control rate, "
          "so compare it at equal rates only)")
    (args.out / "evaluation.json").write_text(json.dumps(
        {"args": {k: str(v) for k, v in vars(args).items()}, "train_s": train_s, "summary": table,
         "trials": results}, indent=2))


if __name__ == "__main__":
    main()
