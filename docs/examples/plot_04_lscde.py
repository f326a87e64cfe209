"""
LSCDE: fit a conditional density and sample from it
===================================================

Least-squares conditional density estimation (book §10.1.3) models ``p(y | x)`` as a
non-negative combination of Gaussian kernels over ``(x, y)`` pairs, fitted in closed form,
its width ``sigma`` and regulariser ``lam`` chosen by cross-validation. Unlike a Gaussian
process it can represent a density with two modes, which is why the book uses it for
transition models ``p(s' | s, a)`` with bimodal noise (§10.3).
"""

# %%
# Data with two branches
# ----------------------
# ``y = +x`` or ``y = -x`` with probability 1/2 each, plus noise: the mean ``E[y|x] = 0``
# says nothing about where ``y`` is.
import matplotlib.pyplot as plt
import numpy as np

from statrl_drake.density import LSCDE

rng = np.random.default_rng(0)
x = rng.uniform(-2, 2, size=(300, 1))
sign = rng.choice([-1.0, 1.0], size=(300, 1))
y = sign * x + 0.2 * rng.normal(size=(300, 1))

model = LSCDE(n_centers=100, random_state=0).fit(x, y)
print(f"chosen by {model.n_folds}-fold CV: sigma = {model.sigma_:.3g}, lam = {model.lam_:.3g}")

# %%
# Density and samples
# -------------------
# ``log_density(X, Y)`` evaluates ``log p-hat(y|x)`` row by row; ``sample(X, rng)`` draws one
# ``y`` per row of ``X``: here 20 draws at each of 40 inputs.
grid_x, grid_y = np.meshgrid(np.linspace(-2, 2, 81), np.linspace(-3, 3, 121))
log_p = model.log_density(grid_x.reshape(-1, 1), grid_y.reshape(-1, 1)).reshape(grid_x.shape)
x_new = np.repeat(np.linspace(-1.9, 1.9, 40), 20)[:, None]
y_new = model.sample(x_new, rng=np.random.default_rng(1))

fig, (left, right) = plt.subplots(1, 2, figsize=(9.5, 3.6), sharey=True)
left.pcolormesh(grid_x, grid_y, np.exp(log_p), shading="auto", cmap="viridis")
left.scatter(x, y, s=4, c="white", alpha=0.5)
left.set(xlabel="x", ylabel="y", title="p-hat(y | x) and the training pairs")
right.scatter(x_new, y_new, s=4, c="tab:orange")
right.set(xlabel="x", title="samples y ~ p-hat(y | x)")
fig.tight_layout()
plt.show()

# %%
# The held-out score
# ------------------
# ``score`` is the mean held-out log-likelihood (higher is better, as in scikit-learn);
# ``cde_error`` is the book's squared-loss criterion of Table 11.1 (lower is better).
x_test = rng.uniform(-2, 2, size=(300, 1))
y_test = rng.choice([-1.0, 1.0], size=(300, 1)) * x_test + 0.2 * rng.normal(size=(300, 1))
print(f"held-out mean log-likelihood {model.score(x_test, y_test):.3f}")
print(f"held-out CDE error {model.cde_error(x_test, y_test):.3f}")
