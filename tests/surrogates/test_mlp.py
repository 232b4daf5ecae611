import numpy as np
import pytest

from surrogates.mlp import MLP, _CompactLBFGS


def _data(n, seed):
    X = np.random.default_rng(seed).uniform(-1, 1, (n, 2))
    return X, np.column_stack([np.sin(2 * X[:, 0]) + X[:, 1] ** 2, X[:, 0] * X[:, 1]])


def _small(**kw):
    kw = {"hidden": (16, 16), "max_epochs": 200, "lbfgs_steps": 40, "patience": 200, "learning_rate": 1e-2,
          "log_inputs": None, "log_outputs": None, "extrapolation": "ignore", **kw}
    return MLP(**kw)


def test_fits_a_smooth_function_to_a_tolerance():
    X, Y = _data(200, 0)
    Xt, Yt = _data(200, 1)
    model = _small().fit(X, Y)
    err = np.abs(model.predict(Xt) - Yt)
    assert np.max(err) < 0.03, np.max(err)
    assert np.sqrt(np.mean(err**2)) < 0.005
    assert 1 <= model.best_epoch_ <= model.n_epochs_ <= 200
    assert 1 <= model.lbfgs_steps_ <= 40


def test_lbfgs_polishing_lowers_the_validation_error():
    X, Y = _data(200, 0)
    adam = _small(lbfgs_steps=0).fit(X, Y)
    both = _small().fit(X, Y)
    assert both.validation_mse_ < 0.5 * adam.validation_mse_


def test_deterministic_on_cpu_for_a_seed():
    X, Y = _data(80, 2)
    a = MLP(hidden=(16,), max_epochs=100, lbfgs_steps=10, random_state=7).fit(X, Y).predict(X)
    b = MLP(hidden=(16,), max_epochs=100, lbfgs_steps=10, random_state=7).fit(X, Y).predict(X)
    c = MLP(hidden=(16,), max_epochs=100, lbfgs_steps=10, random_state=8).fit(X, Y).predict(X)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_no_predictive_std_and_bad_parameters():
    X, Y = _data(40, 3)
    model = MLP(hidden=(8,), max_epochs=20, lbfgs_steps=0).fit(X, Y)
    assert MLP.supports["return_std"] is False
    with pytest.raises(ValueError, match="gives no predictive standard deviation"):
        model.predict(X, return_std=True)
    with pytest.raises(ValueError, match="activation must be one of"):
        MLP(activation="relu6").fit(X, Y)
    with pytest.raises(ValueError, match="validation_fraction"):
        MLP(validation_fraction=0.9).fit(X, Y)
    with pytest.raises(ValueError, match="device must be a torch device"):
        MLP(device="abacus", max_epochs=5).fit(X, Y)


def test_cuda_device_when_present():
    import torch

    X, Y = _data(80, 4)
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="torch sees no CUDA device"):
            MLP(device="cuda", max_epochs=5).fit(X, Y)
        return
    cpu = _small().fit(X, Y).predict(X)
    gpu = _small(device="cuda").fit(X, Y).predict(X)
    assert np.max(np.abs(gpu - cpu)) < 0.05  # same seed; GPU kernels round differently


@pytest.mark.parametrize("dtype", ["float32", "float64", "mixed"])
def test_polishing_that_never_improves_keeps_the_best_adam_weights(dtype, monkeypatch):
    import torch

    def worse(self):  # every L-BFGS step moves the weights away and is never the best
        with torch.no_grad():
            self.flat.add_(1.0)
        self.loss, self.grad = self.fg(self.flat)
        return self.loss

    X, Y = _data(60, 3)
    adam = _small(dtype=dtype, max_epochs=60, lbfgs_steps=0).fit(X, Y)
    monkeypatch.setattr(_CompactLBFGS, "step", worse)
    kept = _small(dtype=dtype, max_epochs=60, lbfgs_steps=3).fit(X, Y)
    for a, b in zip(adam.weights_ + adam.biases_, kept.weights_ + kept.biases_, strict=True):
        np.testing.assert_array_equal(a, b)


def test_float32_and_float64_training_agree_to_the_fit_error():
    X, Y = _data(200, 0)
    Xt, _ = _data(100, 1)
    single, double = _small(dtype="float32").fit(X, Y), _small(dtype="float64").fit(X, Y)
    assert all(w.dtype == np.float64 for w in single.weights_)  # stored and applied in float64
    assert np.max(np.abs(single.predict(Xt) - double.predict(Xt))) < 0.03  # the fit tolerance above


def test_compact_lbfgs_takes_the_iterates_of_torchs_lbfgs():
    # reference: torch.optim.LBFGS (two-loop recursion, Nocedal 1980) on the same strictly convex quadratic, with a
    # memory of 5 pairs that the iterations overwrite; the compact form (Byrd, Nocedal & Schnabel 1994) is the
    # same matrix, so in float64 the iterates agree to round-off (1e-12 measured), and both approach the minimiser
    # A^-1 b (to 2e-5 of its largest entry when torch's tolerance_change stops them)
    import torch

    rng = np.random.default_rng(0)
    Q = np.linalg.qr(rng.standard_normal((30, 30)))[0]
    A = torch.as_tensor(Q @ np.diag(np.logspace(0, 2, 30)) @ Q.T)
    b = torch.as_tensor(rng.standard_normal(30))

    def f(x):
        return 0.5 * x @ (A @ x) - b @ x

    x_ref = torch.zeros(30, dtype=torch.float64, requires_grad=True)
    ref = torch.optim.LBFGS([x_ref], lr=1.0, max_iter=20, history_size=5, line_search_fn="strong_wolfe")

    def closure():
        ref.zero_grad()
        loss = f(x_ref)
        loss.backward()
        return loss

    def loss_and_grad(x):
        x.grad = None
        with torch.enable_grad():
            loss = f(x)
            loss.backward()
        return float(loss.detach()), x.grad

    x_new = torch.zeros(30, dtype=torch.float64, requires_grad=True)
    new = _CompactLBFGS(torch, x_new, loss_and_grad, history=5)
    for _ in range(3):
        ref.step(closure)
        new.step()
        np.testing.assert_allclose(x_new.detach().numpy(), x_ref.detach().numpy(), rtol=0, atol=1e-9)
    assert ref.state[x_ref]["n_iter"] == new.n_iter > 40  # the third step ends on torch's tolerance_change
    exact = np.linalg.solve(A.numpy(), b.numpy())
    np.testing.assert_allclose(x_new.detach().numpy(), exact, rtol=0, atol=1e-4 * np.abs(exact).max())


def test_init_model_starts_from_the_fitted_network_in_the_new_scaling():
    # a model fitted on a quarter of the inputs' range and outputs of another mean and spread: the warm start on
    # all points maps its first and last layers into the new scaling, so one Adam step of 1e-12 predicts as it
    # does (float32 training: about 1e-7 of the outputs' scale), and a wrong map would be off by O(1)
    X, Y = _data(200, 0)
    part = X[:, 0] < -0.5
    init = _small(lbfgs_steps=0, max_epochs=50).fit(X[part], Y[part])
    warm = _small(init_model=init, max_epochs=1, lbfgs_steps=0, learning_rate=1e-12).fit(X, Y)
    assert not np.allclose(warm.x_center_, init.x_center_) and not np.allclose(warm.y_mean_, init.y_mean_)
    np.testing.assert_allclose(warm.predict(X), init.predict(X), rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match="hidden widths"):
        _small(hidden=(8,), init_model=init, max_epochs=1).fit(X, Y)


def test_adam_and_the_plateau_halving_are_torchs_bit_for_bit():
    # reference: torch.optim.Adam (L2 weight decay) with ReduceLROnPlateau(factor 0.5, min_lr 1e-6) on a small
    # network; the validation metric plateaus, so the learning rate is halved several times on the way
    import torch

    from surrogates.mlp import _Adam, _FlatNetwork

    torch.manual_seed(0)
    seq = torch.nn.Sequential(torch.nn.Linear(2, 8), torch.nn.SiLU(), torch.nn.Linear(8, 1))
    x = torch.linspace(-1, 1, 40).reshape(20, 2)
    y = torch.sin(3 * x[:, :1]) * x[:, 1:]
    runs = []
    for ours in (False, True):
        net = _FlatNetwork(torch, seq, "silu", "cpu", torch.float32)
        net.flat.requires_grad_(True)  # both runs take autograd's gradient
        if ours:
            opt = _Adam(torch, net.flat, 0.05, 1e-4, patience=3)
        else:
            ref = torch.optim.Adam([net.flat], lr=0.05, weight_decay=1e-4)
            sched = torch.optim.lr_scheduler.ReduceLROnPlateau(ref, factor=0.5, patience=3, min_lr=1e-6)
        lrs = []
        for _ in range(150):
            net.flat.grad = None
            torch.mean((net(x) - y) ** 2).backward()
            opt.step(net.flat.grad) if ours else ref.step()
            with torch.no_grad():
                metric = float(torch.mean((net(x[::2]) - y[::2]) ** 2))
            opt.plateau(metric) if ours else sched.step(metric)
            lrs.append(opt.lr if ours else ref.param_groups[0]["lr"])
        runs.append((net.flat.detach().numpy().copy(), lrs))
    assert len(set(runs[0][1])) > 3  # the plateau halving was exercised
    assert runs[0][1] == runs[1][1]
    np.testing.assert_array_equal(runs[0][0], runs[1][0])


@pytest.mark.parametrize("activation", ["silu", "tanh", "gelu_tanh"])
@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_written_out_backward_pass_is_autograds_bit_for_bit(activation, dtype):
    # reference: loss.backward() through torch's autograd on the same flat-weight network (the training loop's
    # gradient before the backward pass was written out); the same kernels in the same order give the same bits
    import torch

    from surrogates.mlp import _FlatNetwork

    torch.manual_seed(1)
    widths = [5, 16, 16, 2]
    layers = []
    for a, b in zip(widths[:-1], widths[1:], strict=True):
        layers += [torch.nn.Linear(a, b), torch.nn.Tanh()]
    dt = getattr(torch, dtype)
    net = _FlatNetwork(torch, torch.nn.Sequential(*layers[:-1]), activation, "cpu", dt)
    x, y = torch.randn(37, 5, dtype=dt), torch.randn(37, 2, dtype=dt)
    for _ in range(2):  # the second call reuses the gradient buffer and the layer views
        loss, grad = net.loss_and_grad(x, y)
        ref = net.flat.detach().clone().requires_grad_(True)
        net_ref = _FlatNetwork(torch, torch.nn.Sequential(*layers[:-1]), activation, "cpu", dt)
        net_ref.flat = ref
        ref_loss = torch.mean((net_ref(x) - y) ** 2)
        ref_loss.backward()
        assert float(loss) == float(ref_loss.detach())
        assert torch.equal(grad, ref.grad)
        assert float(grad.abs().max()) > 0
        with torch.no_grad():
            net.flat.sub_(0.1 * grad)  # in place, as the optimisers update it: the kept views follow
