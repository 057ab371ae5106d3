"""Behaviour cloning on the CPU: a small MLP from the state to the action, trained on exactly the
frames calibra landed (the steps view of the dataset, after any corruption)."""

import warnings

import numpy as np


def train(states: np.ndarray, actions: np.ndarray, seed: int, hidden=(256, 256), epochs: int = 200):
    """A policy ``act(obs) -> action`` fitted on (state, action) pairs."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    finite = np.isfinite(states).all(1) & np.isfinite(actions).all(1)
    x, y = states[finite].astype(np.float64), actions[finite].astype(np.float64)
    mean, std = x.mean(0), x.std(0) + 1e-6
    net = MLPRegressor(hidden_layer_sizes=hidden, max_iter=epochs, learning_rate_init=1e-3, batch_size=256,
                       random_state=seed, tol=0.0, n_iter_no_change=epochs + 1)
    with warnings.catch_warnings():  # a fixed epoch budget, not convergence, ends training: said once here
        warnings.simplefilter("ignore", ConvergenceWarning)
        net.fit((x - mean) / std, y)

    def act(obs: np.ndarray) -> np.ndarray:
        return net.predict(((obs - mean) / std)[None, :])[0]

    return act
