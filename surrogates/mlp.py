"""Multilayer-perceptron surrogate: a small PyTorch network on standardised inputs and outputs.

Training: Adam on the mean-squared error of the standardised outputs, full batch (or mini-batches), the
learning rate halved when the validation loss stalls, early stopping on a validation split held out from the
training set (the weights of the best validation epoch are kept); then full-batch L-BFGS polishing under the
same early stopping, which on a few hundred smooth points lowers the error by an order of magnitude. The
initial weights come from ``torch.manual_seed(random_state)`` inside a forked generator and the split and batches from
``numpy.random.default_rng(random_state)``, so a fit on the CPU is repeatable for a given seed. ``device``
selects where training runs (``"cpu"``, ``"cuda"``); the fitted weights are kept as numpy arrays and
prediction is a numpy forward pass, so it is fast on large batches, needs no torch and gives identical numbers
after the registry round trip.
"""

from __future__ import annotations

import logging

import numpy as np

from .protocol import Surrogate

logger = logging.getLogger(__name__)

__all__ = ["ACTIVATIONS", "MLP"]

ACTIVATIONS = ("silu", "tanh", "gelu_tanh")
DTYPES = ("float64", "float32", "mixed")


def _act_numpy(name: str, x: np.ndarray) -> np.ndarray:
    if name == "tanh":
        return np.tanh(x)
    if name == "silu":
        return x / (1.0 + np.exp(-x))
    c = np.sqrt(2.0 / np.pi)
    return 0.5 * x * (1.0 + np.tanh(c * (x + 0.044715 * x**3)))


class _FlatNetwork:
    """A ``torch.nn.Sequential`` of linear layers and activations with all its weights in one flat tensor.

    The optimisers then update one tensor instead of one per layer (Adam's elementwise update and L-BFGS's
    flattened gradient are the same numbers, in a fraction of the calls); the forward pass applies
    ``torch.nn.functional.linear`` to views of the flat tensor, the operations of the layers it replaces.

    :meth:`loss_and_grad` is the mean-squared error and its gradient by a backward pass written out with the
    kernels that torch's autograd calls for these operations (``AddmmBackward0``: ``grad @ W`` and
    ``grad^T @ input``, the bias gradient summed over the rows; ``silu_backward`` / ``tanh_backward`` /
    ``gelu_backward``; ``MeanBackward0`` and ``PowBackward0``: ``(1 / N) * (2 r)``), in the same order, so the
    gradient is autograd's to the last bit on the tested shapes (tests/surrogates/test_mlp.py) without the graph's
    bookkeeping: Table 1's twelve MLP fits gave the same weights in 0.74-0.78 of the CPU time
    (benchmarks/bench_mlp_fits.py). Not on every shape: three one-layer (6,) networks on 40 rows ended 3e-9 apart
    (relative; not traced, presumably BLAS summing a weight gradient in another order than autograd's).
    """

    def __init__(self, torch, seq, activation: str, device, dtype):
        self.torch = torch
        params = list(seq.parameters())
        self.shapes = [tuple(p.shape) for p in params]
        self.sizes = [p.numel() for p in params]
        with torch.no_grad():
            self.flat = torch.cat([p.detach().reshape(-1) for p in params]).to(device=device, dtype=dtype)
        F, aten = torch.nn.functional, torch.ops.aten
        self._kept: dict = {}
        self.act = {"silu": F.silu, "tanh": torch.tanh,
                    "gelu_tanh": lambda x: F.gelu(x, approximate="tanh")}[activation]
        # d(activation) as autograd computes it: from the pre-activation z (silu, gelu) or the output a (tanh)
        self.act_backward = {"silu": lambda g, z, a: aten.silu_backward(g, z),
                             "tanh": lambda g, z, a: aten.tanh_backward(g, a),
                             "gelu_tanh": lambda g, z, a: aten.gelu_backward(g, z, approximate="tanh")}[activation]

    def unflatten(self, flat):
        """The per-layer tensors (weight, bias, weight, ...) of a flat vector, as views."""
        return [v.view(shape) for v, shape in zip(flat.split(self.sizes), self.shapes, strict=True)]

    def _views(self, name: str, flat):
        """:meth:`unflatten` of ``flat``, kept while ``flat`` is the same tensor (the optimisers update it in
        place, and views follow their base); not kept for a tensor that autograd tracks (its split views may not
        outlive an in-place update)."""
        if flat.requires_grad:
            return self.unflatten(flat)
        kept = self._kept.get(name)
        if kept is None or kept[0] is not flat:
            kept = self._kept[name] = (flat, self.unflatten(flat))
        return kept[1]

    def __call__(self, x):
        params = self._views("flat", self.flat)
        last = len(params) // 2 - 1
        for i in range(last + 1):
            x = self.torch.nn.functional.linear(x, params[2 * i], params[2 * i + 1])
            if i < last:
                x = self.act(x)
        return x

    def loss_and_grad(self, x, y):
        """``mean((net(x) - y)^2)`` and its gradient with respect to the flat weights, in a buffer that the
        next call overwrites."""
        torch = self.torch
        with torch.no_grad():
            params = self._views("flat", self.flat)
            weights, biases = params[0::2], params[1::2]
            grad = self._kept.get("grad", (None,))[0]
            if grad is None or grad.dtype != self.flat.dtype or grad.device != self.flat.device:
                grad = torch.empty_like(self.flat)
            grads = self._views("grad", grad)
            inputs, pre = [x], []
            for W, b in zip(weights[:-1], biases[:-1], strict=True):
                z = torch.addmm(b, inputs[-1], W.t())
                pre.append(z)
                inputs.append(self.act(z))
            r = torch.addmm(biases[-1], inputs[-1], weights[-1].t()) - y
            loss = torch.mean(r**2)
            d = (torch.ones_like(r) / r.numel()) * (2.0 * r)
            for i in range(len(weights) - 1, -1, -1):
                torch.mm(d.t(), inputs[i], out=grads[2 * i])
                torch.sum(d, 0, out=grads[2 * i + 1])
                if i > 0:
                    d = self.act_backward(d.mm(weights[i]), pre[i - 1], inputs[i])
        return loss, grad


class _Adam:
    """Adam (Kingma & Ba 2015) on one tensor with the learning rate halved on a validation plateau: the arithmetic
    of ``torch.optim.Adam`` (its single-tensor CPU path, L2 ``weight_decay``) and of
    ``torch.optim.lr_scheduler.ReduceLROnPlateau`` (mode min, relative threshold 1e-4, no cooldown), written out:
    constructing the first ``torch.optim`` optimiser of a process imports torch's compiler stack (about 1.8 s of
    CPU time, as much as a quarter of a Table 1 fit)."""

    def __init__(self, torch, param, lr: float, weight_decay: float, patience: int, factor=0.5, min_lr=1e-6):
        self.torch, self.param, self.lr, self.weight_decay = torch, param, float(lr), float(weight_decay)
        self.exp_avg = torch.zeros_like(param, memory_format=torch.preserve_format)
        self.exp_avg_sq = torch.zeros_like(param, memory_format=torch.preserve_format)
        self.n_steps = 0
        self.patience, self.factor, self.min_lr = int(patience), float(factor), float(min_lr)
        self.best, self.n_bad = float("inf"), 0

    def step(self, grad) -> None:
        """One update from the gradient ``grad`` (torch's ``_single_tensor_adam`` with betas 0.9, 0.999, eps
        1e-8)."""
        beta1, beta2 = 0.9, 0.999
        with self.torch.no_grad():
            if self.weight_decay != 0:
                grad = grad.add(self.param, alpha=self.weight_decay)
            self.n_steps += 1
            self.exp_avg.lerp_(grad, 1 - beta1)
            self.exp_avg_sq.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
            step = float(self.n_steps)
            step_size = self.lr / (1 - beta1**step)
            denom = (self.exp_avg_sq.sqrt() / (1 - beta2**step) ** 0.5).add_(1e-8)
            self.param.addcdiv_(self.exp_avg, denom, value=-step_size)

    def plateau(self, metric: float) -> None:
        """The scheduler's step: halve the learning rate (not below ``min_lr``) after more than ``patience``
        epochs without a relative improvement of 1e-4."""
        if metric < self.best * (1.0 - 1e-4):
            self.best, self.n_bad = metric, 0
        else:
            self.n_bad += 1
        if self.n_bad > self.patience:
            new_lr = max(self.lr * self.factor, self.min_lr)
            if self.lr - new_lr > 1e-8:
                self.lr = new_lr
            self.n_bad = 0


class _CompactLBFGS:
    """Full-batch L-BFGS of torch's ``torch.optim.LBFGS`` (strong-Wolfe line search) with the inverse-Hessian
    product in compact form.

    The iteration is torch's: the first direction is the steepest descent with the step
    ``min(1, 1 / |g|_1)``, a pair ``(s, y)`` enters the memory when ``y.s > 1e-10``, the initial inverse Hessian
    is ``gamma I`` with ``gamma = s.y / y.y`` of the newest pair, the line search is torch's own
    ``_strong_wolfe``, and a step of ``max_iter`` iterations ends on torch's tolerances (``tolerance_grad`` 1e-7,
    ``tolerance_change`` 1e-9, at most ``1.25 max_iter`` evaluations). Only the product ``H g`` differs in
    arithmetic: torch's two-loop recursion costs ``4 m`` vector operations of Python dispatch per iteration (with
    ``m = 50`` pairs about twice the forward and backward pass of a 64-wide network on 400 rows), the compact
    form ``H = gamma I + [S gamma Y] M [S gamma Y]^T`` (Byrd, Nocedal & Schnabel 1994, Eq. 3.1 and Theorem 2.2)
    costs four matrix-vector products with the stacked pairs and ``m x m`` triangular solves, with ``S^T Y`` and
    ``Y^T Y`` updated by three products per new pair. The small matrices are kept in float64.

    References
    ----------
    R. H. Byrd, J. Nocedal, R. B. Schnabel, "Representations of quasi-Newton matrices and their use in limited
    memory methods", Mathematical Programming 63 (1994) 129-156.
    """

    def __init__(self, torch, flat, loss_and_grad, history: int, max_iter: int = 20):
        from torch.optim.lbfgs import _strong_wolfe

        self.torch, self.flat, self.fg, self.m, self.max_iter = torch, flat, loss_and_grad, int(history), max_iter
        self.strong_wolfe = _strong_wolfe
        p = flat.numel()
        self.W = torch.zeros((2 * self.m, p), dtype=flat.dtype, device=flat.device)  # rows: s_0..s_m-1, y_0..
        self.SY = np.zeros((self.m, self.m))  # SY[i, j] = s_i . y_j, in slot order
        self.YY = np.zeros((self.m, self.m))
        self.slots: list[int] = []  # slots of the stored pairs, oldest first
        self.gamma = 1.0
        self.loss, self.grad = loss_and_grad(flat)
        self.n_iter = 0
        self.d = self.t = self.prev_grad = None

    def _products(self, g, s, y, ys: float) -> np.ndarray:
        """``[S Y]^T g`` after storing the pair (s, y) when ``ys > 1e-10`` (replacing the oldest when the memory
        is full) and updating S^T Y and Y^T Y: one product of the stacked pairs with ``[g, s, y]``."""
        torch, m = self.torch, self.m
        if not ys > 1e-10:
            return (self.W @ g).double().cpu().numpy()
        k = self.slots.pop(0) if len(self.slots) == m else len(self.slots)
        self.slots.append(k)
        self.W[k], self.W[m + k] = s, y
        # (3, p) @ (p, 2m): a product with three columns, W @ [g s y], is several times slower in torch's CPU BLAS
        P = (torch.stack([g, s, y]) @ self.W.T).T.double().cpu().numpy()
        self.SY[:, k] = P[:m, 2]  # s_i . y_k
        self.SY[k, :] = P[m:, 1]  # s_k . y_j
        self.YY[:, k] = self.YY[k, :] = P[m:, 2]
        self.gamma = ys / P[m + k, 2]
        return P[:, 0]

    def _direction(self, g, Wg: np.ndarray):
        """``-H g`` with H in compact form: ``H g = gamma g + S a - gamma Y c``, ``c = R^-1 S^T g``,
        ``a = R^-T ((D + gamma Y^T Y) c - gamma Y^T g)``, R the upper triangle of S^T Y (chronological order)
        and D its diagonal; ``Wg = [S Y]^T g``."""
        import scipy.linalg

        idx = np.array(self.slots)
        u, v = Wg[idx], Wg[self.m + idx]
        SY = self.SY[np.ix_(idx, idx)]
        R = np.triu(SY)
        c = scipy.linalg.solve_triangular(R, u, lower=False, check_finite=False)
        rhs = np.diag(SY) * c + self.gamma * (self.YY[np.ix_(idx, idx)] @ c) - self.gamma * v
        a = scipy.linalg.solve_triangular(R, rhs, trans="T", lower=False, check_finite=False)
        coef = np.zeros(2 * self.m)
        coef[idx], coef[self.m + idx] = a, -self.gamma * c
        coef = self.torch.as_tensor(coef, dtype=g.dtype, device=g.device)
        return -(self.gamma * g + coef @ self.W)

    def _evaluate(self, x, t, d):
        """Loss and gradient at ``x + t d`` (the line search's objective); the parameters are left at x."""
        with self.torch.no_grad():
            self.flat.add_(d, alpha=t)
        out = self.fg(self.flat)
        with self.torch.no_grad():
            self.flat.copy_(x)
        return out

    def step(self) -> float:
        """Up to ``max_iter`` iterations (torch's ``LBFGS.step`` with ``lr = 1``); the loss at the new point."""
        torch, tol_grad, tol_change = self.torch, 1e-7, 1e-9
        max_eval, evals = self.max_iter * 5 // 4, 1
        if float(self.grad.abs().max()) <= tol_grad:
            return self.loss
        for n in range(1, self.max_iter + 1):
            self.n_iter += 1
            g = self.grad
            if self.n_iter == 1:
                d = -g
            else:
                y, s = g - self.prev_grad, self.d * self.t
                Wg = self._products(g, s, y, float(y.dot(s)))
                d = self._direction(g, Wg) if self.slots else -g
            self.prev_grad, prev_loss = g.clone(), self.loss
            t = min(1.0, 1.0 / float(g.abs().sum())) if self.n_iter == 1 else 1.0
            gtd = g.dot(d)
            if gtd > -tol_change:
                break
            x = self.flat.detach().clone()
            self.loss, self.grad, t, ls_evals = self.strong_wolfe(self._evaluate, x, t, d, self.loss, g, gtd,
                                                                  max_ls=max_eval - evals)
            with torch.no_grad():
                self.flat.add_(d, alpha=t)
            self.d, self.t = d, t
            evals += ls_evals
            if (n == self.max_iter or evals >= max_eval or float(self.grad.abs().max()) <= tol_grad
                    or float((d * t).abs().max()) <= tol_change or abs(self.loss - prev_loss) < tol_change):
                break
        return self.loss


class MLP(Surrogate):
    """Fully connected network ``inputs -> hidden... -> outputs`` with early stopping.

    Parameters
    ----------
    hidden : sequence of int
        Widths of the hidden layers.
    activation : {"silu", "tanh", "gelu_tanh"}
        Hidden-layer activation.
    learning_rate : float
        Initial Adam learning rate [-].
    weight_decay : float
        L2 penalty of Adam [-].
    max_epochs : int
        Upper bound of Adam epochs (default 1500). 600 epochs with the compact L-BFGS polish took 0.59 of the
        training CPU time of 1500 epochs and torch's LBFGS on Table 1's datasets (n = 250, seeds 0-2 of the three
        pairs), but in the main job it lowered the best family's test R2 of the planet-ring friction by 1.2e-4
        (0.99982 to 0.99969; 1500 epochs: 0.99982), so the default stays at 1500; with the compact L-BFGS a fit
        costs about 1.3x the 600-epoch one.
    patience : int
        Adam epochs without validation improvement before Adam stops (a tenth of it for L-BFGS steps).
    lbfgs_steps : int
        Full-batch L-BFGS steps (20 iterations each, strong-Wolfe line search, 50 pairs of memory:
        :class:`_CompactLBFGS`) that polish the best Adam weights, with the same early stopping on the
        validation split; 0 = Adam only. The polishing is most
        of the fit time (on the sun-planet pool of benchmarks/bench_adaptive.py, 250 points: 16.3 s of CPU with
        150 steps, 8.6 s with 50; test R2 0.99974 / 0.99998 and 0.99975 / 0.99997 for h_c / friction), so the
        default is 50.
    validation_fraction : float
        Fraction of the training points held out for early stopping, in (0, 0.5].
    batch_size : int or None
        Mini-batch size; None trains on the full batch.
    random_state : int
        Seed of weights, split and batches.
    device : str
        Torch device for training (``"cpu"``, ``"cuda"``, ``"cuda:0"``).
    dtype : {"float32", "float64", "mixed"}
        Floating-point type of training (``"mixed"``: Adam in float32, the L-BFGS polishing in float64). The
        fitted weights are stored and applied in float64 whatever the training type. float32 is the default: the
        matrix products of a 64-wide network on a few hundred rows are bound by arithmetic, which float32 halves
        (with the flat parameter tensor, a Table 1 fit at n = 250 took 0.57-0.67 of the CPU time of the earlier
        float64 one, benchmarks/bench_fits.py), and on Table 1's datasets its test R2 is within 1e-5 of the
        float64 fit's or above it (sun-planet h_c 0.99995 against 0.99978); the inputs and outputs are scaled to
        O(1), so float32's 1e-7 resolution is far below the fit's error.
    n_threads : int or None
        CPU threads torch uses while training (restored afterwards); one is fastest for networks this small
        and keeps the result independent of the machine's core count. None leaves torch's setting.
    init_model : MLP or None
        A fitted MLP of the same layer widths, activation and input / output transforms whose network starts the
        training instead of random weights (a warm start, e.g. from the fit on a subset of the points). Its first
        and last layers are mapped exactly into this fit's input and output scaling (affine maps of the scaled
        variables), so the starting network predicts what ``init_model`` predicts.
    log_inputs, asinh_inputs, log_outputs, per_load_outputs, mirror_input, odd_outputs, extrapolation, box, box_tol
        Shared parameters, as are ``input_names`` and ``output_names``: see :class:`surrogates.protocol.Surrogate`.
    """

    supports = {"return_std": False}
    family = "mlp"

    def __init__(self, hidden=(64, 64, 64), activation="silu", learning_rate=3e-3, weight_decay=0.0,
                 max_epochs=1500, patience=300, lbfgs_steps=50, validation_fraction=0.15, batch_size=None,
                 random_state=0, device="cpu", dtype="float32", n_threads=1, init_model=None, log_inputs="auto",
                 asinh_inputs="auto", log_outputs="auto", per_load_outputs="auto", mirror_input=None,
                 odd_outputs=("friction",),
                 extrapolation="warn", box=None, box_tol=1e-6, input_names=None, output_names=None):
        self._store_params(locals())

    def _validate(self, n: int) -> None:
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, {self.activation!r} was given")
        if not all(int(h) > 0 for h in self.hidden):
            raise ValueError(f"hidden widths must be positive integers, {list(self.hidden)} was given")
        if not 0.0 < self.validation_fraction <= 0.5:
            raise ValueError(f"validation_fraction must be in (0, 0.5], {self.validation_fraction} was given")
        if self.dtype not in DTYPES:
            raise ValueError(f"dtype must be one of {DTYPES}, {self.dtype!r} was given")
        if n < 4:
            raise ValueError(f"the MLP needs at least 4 training points, n_samples = {n} were given")

    def _fit(self, Z, T):
        import torch

        self._validate(Z.shape[0])
        threads = torch.get_num_threads()
        if self.n_threads is not None:
            torch.set_num_threads(int(self.n_threads))
        try:
            self._train(torch, Z, T)
        finally:
            torch.set_num_threads(threads)

    def _train(self, torch, Z, T):
        dtype = getattr(torch, "float64" if self.dtype == "mixed" else self.dtype)
        try:
            device = torch.device(self.device)
        except (RuntimeError, TypeError) as exc:
            raise ValueError(f"device must be a torch device such as 'cpu' or 'cuda', "
                             f"{self.device!r} was given") from exc
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(f"device {self.device!r} was asked for, but torch sees no CUDA device here; use 'cpu'")
        rng = np.random.default_rng(self.random_state)
        tr, val = self._split(rng, Z.shape[0])
        adam_dtype, lbfgs_dtype = (torch.float32, torch.float64) if self.dtype == "mixed" else (dtype, dtype)
        net = _FlatNetwork(torch, self._network(torch, Z.shape[1], T.shape[1]), self.activation, device,
                           adam_dtype)
        if self.init_model is not None:
            start = np.concatenate([a.ravel() for pair in zip(*self._mapped_init(), strict=True) for a in pair])
            with torch.no_grad():
                net.flat.copy_(torch.as_tensor(start, dtype=adam_dtype, device=device))
        arrays = (Z[tr], T[tr], Z[val], T[val])
        data = [torch.as_tensor(a, dtype=adam_dtype, device=device) for a in arrays]
        best, best_state = self._adam(torch, net, data, rng)
        self.lbfgs_steps_ = 0
        if int(self.lbfgs_steps) > 0:
            # a copy: L-BFGS moves net.flat in place, and best_state must keep the best Adam weights
            net.flat = best_state.to(device=device, dtype=lbfgs_dtype).clone()
            if lbfgs_dtype != adam_dtype:
                data = [torch.as_tensor(a, dtype=lbfgs_dtype, device=device) for a in arrays]
                with torch.no_grad():
                    best = float(torch.mean((net(data[2]) - data[3]) ** 2))
            best, best_state = self._lbfgs(torch, net, data, best, best_state)
        logger.info("MLP: %d Adam epochs (best at %d), %d L-BFGS steps, best validation MSE %.3g",
                    self.n_epochs_, self.best_epoch_, self.lbfgs_steps_, best)
        self.validation_mse_ = best
        params = [p.numpy().astype(np.float64) for p in net.unflatten(best_state)]
        self.weights_ = params[0::2]
        self.biases_ = params[1::2]

    def _mapped_init(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Weights and biases of ``init_model`` in this fit's scaling: with ``z_old = a z + b`` for the scaled
        inputs and ``t = p t_old + q`` for the scaled outputs, ``W_1 -> W_1 diag(a)``, ``b_1 -> b_1 + W_1 b``,
        ``W_L -> diag(p) W_L``, ``b_L -> p b_L + q``."""
        init = self.init_model
        if not isinstance(init, MLP) or not hasattr(init, "weights_"):
            raise ValueError(f"init_model must be a fitted MLP, {type(init).__name__} was given")
        widths = [w.shape[0] for w in init.weights_[:-1]]
        if widths != [int(h) for h in self.hidden] or init.activation != self.activation:
            raise ValueError(f"init_model has hidden widths {widths} and activation {init.activation!r}; "
                             f"this MLP has {list(self.hidden)} and {self.activation!r}")
        for name in ("input_names_", "output_names_", "log_inputs_", "asinh_scales_", "log_outputs_",
                     "per_load_outputs_"):
            if not np.array_equal(np.asarray(getattr(init, name)), np.asarray(getattr(self, name))):
                raise ValueError(f"init_model's {name.rstrip('_')} {list(np.asarray(getattr(init, name)))} differ "
                                 f"from this fit's {list(np.asarray(getattr(self, name)))}")
        W = [w.copy() for w in init.weights_]
        b = [v.copy() for v in init.biases_]
        a = self.x_half_range_ / init.x_half_range_
        shift = (self.x_center_ - init.x_center_) / init.x_half_range_
        b[0] = b[0] + W[0] @ shift
        W[0] = W[0] * a[None, :]
        p = init.y_std_ / self.y_std_
        b[-1] = p * b[-1] + (init.y_mean_ - self.y_mean_) / self.y_std_
        W[-1] = W[-1] * p[:, None]
        return W, b

    def _split(self, rng, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
        """Training and validation rows. With mirror augmentation the rows are [originals, mirrors of
        originals[source]]: a validation point takes its mirror image along, so that the validation split
        stays unseen."""
        source = getattr(self, "_mirror_source", np.zeros(0, dtype=int))
        n = n_rows - source.size
        n_val = max(1, int(round(self.validation_fraction * n)))
        perm = rng.permutation(n)
        val = perm[:n_val]
        in_val = np.zeros(n, dtype=bool)
        in_val[val] = True
        mirrors = n + np.arange(source.size)
        val = np.concatenate([val, mirrors[in_val[source]]])
        tr = np.concatenate([perm[n_val:], mirrors[~in_val[source]]])
        return tr, val

    def _network(self, torch, n_in: int, n_out: int):
        """The network with its initial weights drawn from ``random_state`` in a forked torch generator."""
        widths = [n_in, *[int(h) for h in self.hidden], n_out]
        act = {"silu": torch.nn.SiLU, "tanh": torch.nn.Tanh,
               "gelu_tanh": lambda: torch.nn.GELU(approximate="tanh")}[self.activation]
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(self.random_state) if self.random_state is not None else 0)
            layers = []
            for a, b in zip(widths[:-1], widths[1:], strict=True):
                layers += [torch.nn.Linear(a, b), act()]
            return torch.nn.Sequential(*layers[:-1])

    def _adam(self, torch, net, data, rng):
        """Adam epochs with learning-rate halving and early stopping; the best validation loss and weights."""
        xt, yt, xv, yv = data
        n_train = xt.shape[0]
        opt = _Adam(torch, net.flat, self.learning_rate, self.weight_decay, patience=max(1, int(self.patience) // 4))
        best, best_state, best_epoch, stale = np.inf, None, 0, 0
        batch = None if self.batch_size is None else int(self.batch_size)
        epoch = 0
        for epoch in range(int(self.max_epochs)):
            order = rng.permutation(n_train) if batch else None
            starts = range(0, n_train, batch) if batch else [0]
            for s in starts:
                idx = order[s:s + batch] if batch else slice(None)
                opt.step(net.loss_and_grad(xt[idx], yt[idx])[1])
            with torch.no_grad():
                vloss = float(torch.mean((net(xv) - yv) ** 2))
            opt.plateau(vloss)
            if vloss < best * (1.0 - 1e-6):
                best, best_epoch, stale = vloss, epoch, 0
                best_state = net.flat.detach().cpu().clone()
            else:
                stale += 1
                if stale >= int(self.patience):
                    break
        self.n_epochs_ = epoch + 1
        self.best_epoch_ = best_epoch + 1
        return best, best_state

    def _lbfgs(self, torch, net, data, best, best_state):
        """Full-batch L-BFGS polishing under the same early stopping; the best validation loss and weights."""
        xt, yt, xv, yv = data

        def loss_and_grad(flat):  # a copy: the line search keeps gradients of several points
            loss, grad = net.loss_and_grad(xt, yt)
            return float(loss), grad.clone()

        lbfgs = _CompactLBFGS(torch, net.flat, loss_and_grad, history=50)
        stale = 0
        for step in range(int(self.lbfgs_steps)):
            loss = lbfgs.step()
            with torch.no_grad():
                vloss = float(torch.mean((net(xv) - yv) ** 2))
            if not (np.isfinite(loss) and np.isfinite(vloss)):
                break
            self.lbfgs_steps_ = step + 1
            if vloss < best * (1.0 - 1e-6):
                best, stale = vloss, 0
                best_state = net.flat.detach().cpu().clone()
            else:
                stale += 1
                if stale >= max(1, int(self.patience) // 10):
                    break
        return best, best_state

    def _predict(self, Z, return_std):
        a = Z
        last = len(self.weights_) - 1
        for i, (W, b) in enumerate(zip(self.weights_, self.biases_, strict=True)):
            a = a @ W.T + b
            if i < last:
                a = _act_numpy(self.activation, a)
        return a, None

    def _get_state(self):
        state = {}
        for i, (W, b) in enumerate(zip(self.weights_, self.biases_, strict=True)):
            state[f"layer{i}.weight"] = W
            state[f"layer{i}.bias"] = b
        return state

    def _set_state(self, arrays):
        n = len([k for k in arrays if k.endswith(".weight")])
        self.weights_ = [np.asarray(arrays[f"layer{i}.weight"], dtype=float) for i in range(n)]
        self.biases_ = [np.asarray(arrays[f"layer{i}.bias"], dtype=float) for i in range(n)]
