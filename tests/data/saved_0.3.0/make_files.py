"""Files saved by statrl_drake 0.3.0 (commit 35bea81), for tests/test_io.py: each estimator
fitted on a small seeded data set, saved, with its predictions at fixed queries."""
import json, pathlib, sys
import numpy as np
import statrl_drake
from statrl_drake.density import LSCDE, EpsNeighbourKDE, GaussianProcessModel, BootstrapEnsemble
from statrl_drake.reduction import ReducedDensity, SCEReducer
out = pathlib.Path(sys.argv[1])
assert "frozen-35bea81" in statrl_drake.__file__, statrl_drake.__file__
rng = np.random.default_rng(0)
X = rng.uniform(-1, 1, (60, 2)); Y = np.sin(X[:, :1] * 2) + 0.1 * rng.standard_normal((60, 1))
Xq = rng.uniform(-1, 1, (5, 2)); Yq = np.sin(Xq[:, :1] * 2)
models = {
  "lscde": LSCDE(n_centers=20, random_state=0),
  "lscde_per_input": LSCDE(n_centers=20, widths="per_input", width_sweeps=1, random_state=0),
  "lscde_fixed": LSCDE(n_centers=20, sigma=0.5, lam=0.1, random_state=0),
  "kde": EpsNeighbourKDE(random_state=0),
  "gp": GaussianProcessModel(random_state=0),
  "ensemble": BootstrapEnsemble(LSCDE(n_centers=10, sigma=0.5, lam=0.1), n_members=2, random_state=0),
}
expect = {"X": Xq.tolist(), "Y": Yq.tolist()}
for name, m in models.items():
    m.fit(X, Y)
    m.save(out / f"{name}.npz")
    expect[name] = {"log_density": m.log_density(Xq, Yq).tolist(),
                    "sample": m.sample(Xq, np.random.default_rng(1)).tolist()}
    if hasattr(m, "cv_scores_"):
        cv = m.cv_scores_
        expect[name]["cv_scores_"] = None if cv is None else np.asarray(cv).tolist()
LSCDE(n_centers=20).save(out / "lscde_unfitted.npz")
(out / "expected.json").write_text(json.dumps(expect, indent=1))
