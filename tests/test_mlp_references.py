"""benchmarks/learning/offpolicy_mlp_reference.py: SAC's squashed-Gaussian log-probability against
torch's own transformed distribution, and both yardsticks' runs as cleancrit.report reads them."""

import importlib.util
import pathlib

import torch
from torch.distributions import Normal, TransformedDistribution
from torch.distributions.transforms import AffineTransform, TanhTransform

from cleancrit import report

spec = importlib.util.spec_from_file_location(
    "offpolicy_mlp_reference",
    pathlib.Path(__file__).parents[1] / "benchmarks" / "learning" / "offpolicy_mlp_reference.py",
)
reference = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reference)


def test_sac_log_probability_is_the_squashed_gaussians():
    torch.manual_seed(0)
    actor = reference.SquashedGaussian(3, 2, 16, scale=3.0)
    obs = torch.randn(64, 3)
    action, logp, _ = actor(obs)
    mean, log_std = actor.body(obs).chunk(2, -1)
    std = (-5 + 3.5 * (torch.tanh(log_std) + 1)).exp()
    oracle = TransformedDistribution(Normal(mean, std), [TanhTransform(), AffineTransform(0.0, 3.0)])
    inside = action.abs().max(-1).values < 2.999  # torch's inverse tanh is exact away from the bounds
    assert inside.sum() > 32
    torch.testing.assert_close(logp[inside], oracle.log_prob(action).sum(-1)[inside], rtol=1e-4, atol=1e-4)


def test_both_yardsticks_write_a_run_the_report_reads(tmp_path):
    for algo in ("td3", "sac"):
        args = reference.Args(algo=algo, total_timesteps=600, learning_starts=400, hidden=16, runs_dir=str(tmp_path))
        assert reference.main(args) == 0
        (run_dir,) = tmp_path.glob(f"InvertedPendulum-v5__{algo}_mlp_reference__1__*")
        run = report.load_run(str(run_dir))
        assert run.finished and run.seed == 1 and run.algo == f"{algo}_mlp"
        assert len(run.scalars["charts/episodic_return"].values) > 10  # random IP episodes last a few steps
        assert list(run.scalars["charts/SPS"].steps) == [600]
    assert reference.main(reference.Args(env_id="NoSuchEnv-v0", runs_dir=str(tmp_path))) == 2
