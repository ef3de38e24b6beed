"""Golden values for regulus's gSDE head (crates/regulus/src/nn/sde.rs) from Stable-Baselines3's
``StateDependentNoiseDistribution`` with its defaults (full_std, exp, learn_features False,
squash_output False, epsilon 1e-6):

* ``state_dependent_noise.json``: for seeded features z (``batch × p``), means (``batch × d``),
  a log σ matrix (``p × d``) and actions, the distribution's ``log_prob`` and ``entropy`` of
  every row, and the gradients of ``sum(w * log_prob(a) + h * entropy())`` with respect to
  the means and log σ, by autograd; also one exploration matrix per row and the actions
  ``sample()`` draws with them. Cases with d = 1 and d = 2, p = 3 and 4, rows whose features
  are small (σ(s)² near epsilon) and actions far out in the tails.

The features go in with ``requires_grad``: SB3 detaches them, and the script checks that no
gradient reaches them. Computed in float64 from float32 inputs.

Run from the repository root with a Python that has torch and stable-baselines3 (the CI venv
does): ``python tools/make_sde_fixtures.py``; it writes tests/fixtures/sde/.
"""
import stable_baselines3
import torch
from stable_baselines3.common.distributions import StateDependentNoiseDistribution

from fixture_files import dump

SEED = 20270105


def f32(gen, *shape, scale=1.0):
    """Seeded normal values, rounded to float32 and carried as float64."""
    return (torch.randn(*shape, generator=gen, dtype=torch.float64) * scale).to(torch.float32).double()


def case(gen, d, p, batch):
    # Features as a tanh layer gives them, one row of small ones.
    latent = torch.tanh(f32(gen, batch, p, scale=1.5)).to(torch.float32).double()
    latent[1] *= 1e-2
    mean = f32(gen, batch, d, scale=0.7)
    log_std = (f32(gen, p, d, scale=0.5) - 1.0).to(torch.float32).double()

    dist = StateDependentNoiseDistribution(d)
    _, log_std_param = dist.proba_distribution_net(latent_dim=p, log_std_init=-2.0)
    assert log_std_param.shape == (p, d)
    log_std = torch.nn.Parameter(log_std)
    mean = mean.requires_grad_()
    z = latent.clone().requires_grad_()
    dist.proba_distribution(mean, log_std, z)

    # Actions: the distribution's own samples with one exploration matrix per row (SB3's
    # parallel-exploration branch of get_noise), then a few far in the tails.
    matrices = (torch.randn(batch, p, d, generator=gen, dtype=torch.float64)
                * torch.exp(log_std.detach())).to(torch.float32).double()
    dist.exploration_matrices = matrices
    with torch.no_grad():
        samples = dist.sample()
    actions = samples.clone()
    actions[-1] = mean.detach()[-1] + 3.0 * dist.distribution.scale.detach()[-1]
    actions[-2] = actions[-2] - 2.5
    actions = actions.to(torch.float32).double()

    w = f32(gen, batch)
    h = f32(gen, batch)
    log_prob = dist.log_prob(actions)
    entropy = dist.entropy()
    (w * log_prob + h * entropy).sum().backward()
    assert z.grad is None or bool((z.grad == 0).all()), "SB3 detaches the features"
    return {
        "action_dim": d,
        "features": p,
        "latent": latent.flatten().tolist(),
        "mean": mean.detach().flatten().tolist(),
        "log_std": log_std.detach().flatten().tolist(),
        "actions": actions.flatten().tolist(),
        "exploration_matrices": matrices.flatten().tolist(),
        "samples": samples.flatten().tolist(),
        "std": dist.distribution.scale.detach().flatten().tolist(),
        "log_prob": log_prob.detach().tolist(),
        "entropy": entropy.detach().tolist(),
        "grad_log_prob": w.tolist(),
        "grad_entropy": h.tolist(),
        "grad_mean": mean.grad.flatten().tolist(),
        "grad_log_std": log_std.grad.flatten().tolist(),
    }


def main():
    gen = torch.Generator().manual_seed(SEED)
    cases = [case(gen, d, p, batch) for d, p, batch in [(1, 3, 5), (2, 4, 6), (2, 3, 4)]]
    dump("sde", "state_dependent_noise.json", {
        "source": f"stable_baselines3 {stable_baselines3.__version__}, torch {torch.__version__}: "
                  "StateDependentNoiseDistribution(d) defaults",
        "epsilon": 1e-6,
        "cases": cases,
    })


if __name__ == "__main__":
    main()
