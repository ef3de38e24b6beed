"""Train DQN on CartPole-v1 with its tuned preset, evaluate it, and plot its learning curve."""
import sys

import matplotlib.pyplot as plt
import numpy as np
import regulus

out = sys.argv[1] if len(sys.argv) > 1 else "runs/cartpole-dqn"   # a new run directory
run = regulus.train("CartPole-v1", "dqn", out, seed=1, quiet=False)  # the preset, as the CLI uses it
print(f"{run['preset']}: {run['steps']} steps in {run['seconds']:.1f} s, "
      f"mean return {run['mean_return']:.1f} over {len(run['returns'])} episodes")

policy = regulus.load(run["run_dir"])              # SB3-style predict, one observation or a batch
actions, _ = policy.predict(np.zeros((3, 4)))
score = regulus.evaluate(policy, episodes=20, seed=100)  # stepped in Rust, as `regulus eval --json`
print(f"actions {actions}, 20 fresh episodes: {score['mean_return']:.1f} ± {score['std_return']:.1f}")

curve = np.genfromtxt(f"{run['run_dir']}/evaluations.csv", delimiter=",", names=True)
plt.plot(curve["step"], curve["mean_return"], marker="o")
plt.fill_between(curve["step"], curve["mean_return"] - curve["std_return"],
                 curve["mean_return"] + curve["std_return"], alpha=0.3)
plt.xlabel("env steps"), plt.ylabel("evaluation return"), plt.title("DQN on CartPole-v1")
plt.savefig(f"{run['run_dir']}/curve.png", dpi=100)
print(f"wrote {run['run_dir']}/curve.png")
