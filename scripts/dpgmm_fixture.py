#!/usr/bin/env python3
"""Writes tests/fixtures/dpgmm_sklearn.json: data, initial labels and scikit-learn's
BayesianGaussianMixture (Dirichlet process, full covariance, default priors) fitted from those
labels. tests/dpgmm_sklearn.rs fits hsg's DP-GMM from the same labels and compares.

Run once: python3 scripts/dpgmm_fixture.py (needs numpy and scikit-learn; the version used is
recorded in the fixture). Produced with scikit-learn 1.9.1, numpy 2.4.6.
"""
import json
import os

import numpy as np
import sklearn
from sklearn.cluster import KMeans
from sklearn.mixture import BayesianGaussianMixture


def case(name, X, n_components, seed):
    labels = KMeans(n_clusters=n_components, n_init=1, random_state=seed).fit(X).labels_

    class FromLabels(BayesianGaussianMixture):
        def _initialize_parameters(self, X, random_state, *args, **kwargs):
            resp = np.zeros((X.shape[0], self.n_components))
            resp[np.arange(X.shape[0]), labels] = 1.0
            self._initialize(X, resp)

    m = FromLabels(n_components=n_components, weight_concentration_prior_type="dirichlet_process",
                   covariance_type="full", max_iter=500, random_state=seed).fit(X)
    return {
        "name": name,
        "n_components": n_components,
        "tol": m.tol,
        "max_iter": m.max_iter,
        "reg_covar": m.reg_covar,
        "data": X.tolist(),
        "init_labels": labels.tolist(),
        "weights": m.weights_.tolist(),
        "means": m.means_.tolist(),
        "lower_bound": m.lower_bound_,
        "n_iter": m.n_iter_,
        "converged": bool(m.converged_),
    }


def main():
    rng = np.random.default_rng(7)
    # Three well-separated 2-D clusters of different shapes and sizes.
    a = rng.multivariate_normal([0, 0], [[1.0, 0.3], [0.3, 0.5]], 150)
    b = rng.multivariate_normal([8, 1], [[0.4, 0.0], [0.0, 1.5]], 100)
    c = rng.multivariate_normal([3, 9], [[2.0, -0.8], [-0.8, 1.0]], 50)
    two_d = np.vstack([a, b, c])
    # Four 3-D clusters, two of them close.
    d = np.vstack([
        rng.multivariate_normal(mu, np.eye(3) * s, n)
        for mu, s, n in [([0, 0, 0], 1.0, 120), ([10, 0, 0], 0.5, 80), ([0, 10, 5], 2.0, 80), ([3, 2, 0], 0.7, 60)]
    ])
    fixture = {
        "sklearn_version": sklearn.__version__,
        "numpy_version": np.__version__,
        "cases": [case("three_2d", two_d, 6, 0), case("four_3d", d, 8, 1)],
    }
    out = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "dpgmm_sklearn.json")
    with open(out, "w") as f:
        json.dump(fixture, f)
        f.write("\n")
    for c in fixture["cases"]:
        print(c["name"], "n_iter", c["n_iter"], "weights", np.round(c["weights"], 3), "lb", c["lower_bound"])


if __name__ == "__main__":
    main()
