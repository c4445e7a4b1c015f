"""Step control of the guided-projection solver: its options, the continuation and damping rules
replayed on real runs, the messages and the report (the solver's half of issue 24's mutation target)."""

import inspect
import logging
import re

import numpy as np
import pytest

from _surfaces import expand, lifted
from polypat import OptimizationError, PolyMesh, get_registry, lattice
from polypat.optimization import optimize


def _solver(**options):
    return get_registry().get("solver", "guided-projection").factory(**options)


# ------------------------------------------------------------------------- options
# every numeric option of the class docstring: (name, lower bound, upper bound, lower bound
# excluded, whole number, None allowed)
NUMERIC = [
    ("band_patience", 1, None, False, True, True),
    ("min_fade", 0, 1, True, False, False),
    ("settle_iterations", 0, None, False, True, True),
    ("backtrack", 0, None, False, True, False),
    ("reuse_min_unknowns", 0, None, False, True, False),
    ("reuse_factorization", 0, None, False, True, False),
    ("pcg_rtol", 0, None, True, False, False),
    ("pcg_maxiter", 1, None, False, True, False),
    ("mu0", 0, None, False, False, False),
    ("mu_min", 0, None, False, False, False),
    ("mu_max", 0, None, True, False, False),
    ("max_step", 0, None, True, False, False),
    ("max_rejections", 0, None, False, True, False),
    ("patience", 1, None, False, True, False),
    ("stall_ratio", 0, 1, True, False, False),
    ("max_boost", 1, None, False, False, False),
    ("boost_factor", 1, None, True, False, False),
    ("relax_below", 0, 1, False, False, False),
    ("energy_tolerance", 0, None, False, False, False),
]
FLAGS = ["fade_regularizers", "settle", "lm", "continuation"]
CHOICES = {"damping_update": ("classic", "nielsen"), "fast_assembly": (True, False, "auto")}
NAMES = ["boost_terms", "keep_terms", "keep_roles"]


def test_the_option_table_covers_every_option():
    params = set(inspect.signature(type(_solver()).__init__).parameters) - {"self"}
    listed = {n[0] for n in NUMERIC} | set(FLAGS) | set(CHOICES) | set(NAMES) | {"backend"}
    assert params == listed


def test_the_defaults_are_the_documented_measured_choices():
    """The class docstring gives each default with the measurement behind it (backtrack 2, min_fade
    1e-2, settle_iterations 15, band_patience 3, ...): a changed default is a changed product."""
    s = _solver()
    documented = {
        "mu0": 1e-3, "mu_min": 1e-8, "mu_max": 1e6, "max_step": 0.5, "max_rejections": 12,
        "lm": True, "fast_assembly": "auto", "damping_update": "nielsen", "continuation": True,
        "patience": 3, "stall_ratio": 0.7, "max_boost": 100.0, "boost_factor": 3.0,
        "boost_terms": None, "keep_terms": ("closeness", "closeness-barycenter", "boundary"),
        "keep_roles": ("regularizer",), "relax_below": 0.25, "energy_tolerance": 1e-3,
        "reuse_factorization": 0, "pcg_rtol": 1e-8, "pcg_maxiter": 20,
        "reuse_min_unknowns": 5000, "settle": True, "settle_iterations": 15, "backtrack": 2,
        "fade_regularizers": True, "min_fade": 1e-2, "band_patience": 3,
    }  # fmt: skip
    assert {k: getattr(s, k) for k in documented} == documented
    assert s.backend_name == "auto"


def _bounds(low, high, open_low):
    lo = f"> {low:g}" if open_low else f">= {low:g}"
    return " and ".join(b for b in (lo, None if high is None else f"<= {high:g}") if b)


@pytest.mark.parametrize(
    "name,low,high,open_low,integer,none", NUMERIC, ids=[n[0] for n in NUMERIC]
)
def test_numeric_options_are_checked_against_their_bounds(name, low, high, open_low, integer, none):
    # the options a bound would clash with (mu_min <= mu_max) are kept out of the way
    extra = {"mu_min": 0.0} if name == "mu_max" else {}
    bounds = _bounds(low, high, open_low)
    below = low - 1 if integer else low - 0.5
    kind = "a whole number" if integer else "a number"
    # an infinite or NaN whole number is no whole number (it was an OverflowError's traceback)
    rejected = [(below, bounds), (float("inf"), kind if integer else bounds)]
    if integer:
        rejected.append((float("nan"), kind))
    if open_low:
        rejected.append((low, bounds))
    else:
        s = _solver(**{name: low}, **extra)
        assert getattr(s, name) == low and type(getattr(s, name)) is (int if integer else float)
    if high is not None:
        rejected.append((high + 0.5, bounds))
        assert getattr(_solver(**{name: high}, **extra), name) == high
    if integer:
        rejected.append((low + 0.5, kind))
        assert getattr(_solver(**{name: float(low + 2)}), name) == low + 2  # 3.0 is a whole number
    rejected.append(("3", kind))
    if none:
        assert getattr(_solver(**{name: None}), name) is None
    else:
        rejected.append((None, kind))
    for value, what in rejected:
        with pytest.raises(OptimizationError) as exc:
            _solver(**{name: value}, **extra)
        assert str(exc.value) == f"solver option {name} must be {what}, got {value!r}"


@pytest.mark.parametrize("name", FLAGS)
def test_flags_take_only_true_or_false(name):
    assert getattr(_solver(**{name: np.bool_(False)}), name) is False
    for value in ("no", 0, None):
        with pytest.raises(OptimizationError) as exc:
            _solver(**{name: value})
        assert str(exc.value) == f"solver option {name} must be true or false, got {value!r}"


def test_choice_options_name_their_choices():
    assert _solver(damping_update="classic").damping_update == "classic"
    with pytest.raises(OptimizationError) as exc:
        _solver(damping_update="levenberg")
    assert str(exc.value) == (
        "solver option damping_update must be 'classic' or 'nielsen', got 'levenberg'"
    )
    with pytest.raises(OptimizationError) as exc:
        _solver(fast_assembly="yes")
    assert str(exc.value) == "solver option fast_assembly must be True, False or 'auto', got 'yes'"


# ------------------------------------------------------------- runs and their rules
def _mixed_3464():
    return lifted(expand(lattice.planar("hex", 4, 4)), "mixed")


@pytest.fixture  # per test: mutmut maps a module fixture's calls to the first test only
def boosted():
    """(3,4,6,4) on the mixed surface at tolerance 1e-4: the paper's weights stall and the
    continuation raises and relaxes them (measured: x3 at iteration 12, relaxed at 28)."""
    m, ref = _mixed_3464()
    return optimize(m, ref, iterations=40, tolerance=1e-4, beta=1e-6)


def _replay_continuation(
    history, tolerance, patience=3, stall_ratio=0.7, factor=3.0, top=100.0, relax_below=0.25
):
    """The boosts the class docstring's continuation rule gives for this history (a reference
    model: stall above tolerance -> x factor, planar below relax_below x tolerance -> / factor)."""
    boost, last, out = 1.0, None, []
    for k, h in enumerate(history):
        pmax, it, new = h["planarity_max"], h["iteration"], None
        if k >= patience and (last is None or it - last >= patience):
            if pmax < relax_below * tolerance and boost > 1.0 and not h.get("defects"):
                new = max(boost / factor, 1.0)
            elif pmax >= tolerance and pmax > stall_ratio * history[k - patience]["planarity_max"]:
                new = min(boost * factor, top) if boost < top else None
        if new is not None:
            boost, last = new, it
        out.append(new)
    return out


def test_the_continuation_raises_and_relaxes_the_core_weights_by_its_rule(boosted):
    seen = [h.get("planarity_weight") for h in boosted.history]
    assert seen == _replay_continuation(boosted.history, 1e-4)
    boosts = [b for b in seen if b]
    assert boosts[0] == 3.0 and any(b < a for a, b in zip(boosts, boosts[1:]))  # relaxed, too
    w = boosted.solver["final_weights"]
    assert w["planarity"] == boosts[-1] and w["self-intersection"] == pytest.approx(boosts[-1])


def test_boost_terms_choose_what_the_continuation_raises():
    m, ref = _mixed_3464()
    res = optimize(
        m,
        ref,
        iterations=14,
        tolerance=1e-4,
        weights={"planarity": 2.0},
        solver_options={"boost_terms": ["planarity"]},
    )
    # the history gives the planarity term's weight (the user's 2 x the boost), not the boost
    assert [h["planarity_weight"] for h in res.history if h.get("planarity_weight")] == [6.0]
    w = res.solver["final_weights"]
    assert w["planarity"] == 6.0 and w["self-intersection"] == res.weights["self-intersection"]
    assert w["edge-ratio"] == res.weights["edge-ratio"]


def test_classic_and_nielsen_damping_follow_their_rules(boosted):
    m, ref = _mixed_3464()
    classic = optimize(
        m,
        ref,
        iterations=40,
        tolerance=1e-4,
        beta=1e-6,
        solver_options={"damping_update": "classic"},
    )

    def ratios(res):
        d = [h["damping"] - 1e-6 for h in res.history]
        return [
            (b / a) / 10.0 ** h["rejected_trials"]
            for a, b, h in zip(d, d[1:], res.history[1:])
            if min(a, b) > 1e-5  # above the floors
        ]

    # classic: / 3 after a full step, x 2 after a shortened one, x 10 per rejected trial
    r = ratios(classic)
    assert len(r) > 20 and all(min(abs(q - 1 / 3), abs(q - 2)) < 1e-9 for q in r)
    # with steps longer than max_step rejected (no backtracking), x 10 per rejected trial
    short = optimize(
        m,
        ref,
        iterations=15,
        beta=1e-6,
        solver_options={"damping_update": "classic", "max_step": 0.03, "backtrack": 0},
    )
    r = ratios(short)
    assert sum(h["rejected_trials"] for h in short.history) >= 3
    assert all(min(abs(q - 1 / 3), abs(q - 2)) < 1e-9 for q in r)
    # without LM, no damping but beta
    plain = optimize(m, ref, iterations=3, beta=1e-6, solver_options={"lm": False})
    assert [h["damping"] for h in plain.history] == [1e-6] * 3
    # Nielsen's rule follows the gain ratio: factors between 1/3 and 2
    r = ratios(boosted)
    assert all(1 / 3 - 1e-9 <= q <= 2 + 1e-9 for q in r)
    assert sum(min(abs(q - 1 / 3), abs(q - 2)) > 1e-3 for q in r) >= 3


def test_no_reduced_energy_at_the_damping_limit_stops_at_once():
    m, ref = lifted(lattice.planar("hex", 5, 5), "mixed", grid=40)
    # every step is longer than max_step, and there is no backtracking: each trial is rejected
    opts = {"max_step": 1e-9, "backtrack": 0, "mu0": 1e-3, "mu_max": 1e-3}
    res = optimize(m, ref, iterations=10, solver_options=opts)
    assert res.iterations == 0 and res.solver["factorizations"] == 1  # mu0 is the limit already
    assert res.message == (
        "no step reduced the energy (LM damping at its limit); returning the last good iterate"
    )
    assert np.abs(res.mesh.vertices - m.vertices).max() < 1e-12 * m.mean_edge_length  # the input
    more = optimize(
        m, ref, iterations=10, solver_options={**opts, "mu_max": 1e6, "max_rejections": 3}
    )
    assert more.iterations == 0 and more.solver["factorizations"] == 4  # 1 + 3 rejected retries


def test_the_band_weight_is_raised_by_its_rule_and_only_up_to_max_boost():
    from polypat_plugins.solvers.guided_projection import NEAR_PLANAR

    m, ref = lifted(lattice.planar("hex", 5, 5), "mixed", grid=40)
    for patience, top in ((3, 100.0), (1, 9.0), (1, 1.0)):
        res = optimize(
            m,
            ref,
            iterations=40,
            max_deviation="0.01e",
            solver_options={"band_patience": patience, "max_boost": top},
        )
        boost, out, want = 1.0, 0, []
        for h in res.history:
            out = (
                out + 1 if h["band_excess"] > 1.0 and h["planarity_max"] < NEAR_PLANAR * 1e-3 else 0
            )
            new = None
            if out >= patience and boost < top:
                boost = new = min(3.0 * boost, top)
            want.append(new)
        assert [h.get("band_weight") for h in res.history] == want
        assert res.solver["band_boost"] == boost
        assert (boost > 1.0) == (top > 1.0)  # this band binds near planarity


def test_the_energy_rule_converges_only_without_a_recent_boost():
    m, ref = lifted(lattice.planar("hex", 5, 5), "positive", grid=40)
    res = optimize(m, ref, iterations=60)
    assert res.converged and "energy improved by" in res.message
    window = [h["energy"] for h in res.history[-6:-1]]
    rel = (min(window) - res.history[-1]["energy"]) / min(window)
    assert (
        rel < 1e-3
        and f"energy improved by {max(rel, 0):.1e} < 1e-03 over 5 iterations" in res.message
    )
    assert not any(h.get("planarity_weight") for h in res.history[-6:])


def test_without_settle_the_first_planar_iterate_is_returned_with_its_step():
    m, ref = lifted(lattice.planar("hex", 5, 5), "positive", grid=40)
    res = optimize(m, ref, iterations=60, solver_options={"settle": False})
    assert res.converged
    assert re.fullmatch(r"converged: max planarity \S+ < 1e-03, step \S+", res.message), res.message
    p = [h["planarity_max"] for h in res.history]
    assert p[-1] < 1e-3 and min(p[:-1]) >= 1e-3


def test_a_run_ending_while_it_settles_says_since_when_it_was_planar():
    m, ref = _mixed_3464()
    res = optimize(
        m, ref, iterations=30, tolerance=1e-4, solver_options={"settle_iterations": None}
    )
    first = res.solver["first_planar_iteration"]
    assert first is not None and res.iterations == 30
    assert (
        f"(the solver: reached the iteration limit (30); max planarity < 1e-04 since iteration {first}"
        in res.message
    )
    assert res.solver["returned_because"] in (
        "the planar, healthy, fold-free iterate of lowest energy at the given weights",
        "the last iterate: planar, healthy and fold-free",
    )
    assert (res.solver["returned_iteration"] == 30) == (
        res.solver["returned_because"] == "the last iterate: planar, healthy and fold-free"
    )


# -------------------------------------------------------------- the planar input
def test_a_planar_healthy_input_is_returned_unchanged_at_once():
    m = lattice.planar("hex", 4, 4)
    ref = lattice.planar("tri", 12, 12, edge_length=1.5)
    res = optimize(m, ref, iterations=20)
    assert res.converged and res.iterations == 0 and res.history == []
    assert res.message == (
        "converged: the input is planar (max planarity 0.00e+00 < 1e-03) and healthy (edges, band, "
        "no folds): returned unchanged"
    )
    h = res.solver["health"]
    assert (
        h["returned"] == h["last"] and h["returned"]["iteration"] == 0 and "x" not in h["returned"]
    )
    assert h["returned"]["healthy"] and res.solver["returned_iteration"] == 0


def _u_shape(dent=(1.0, 2.0)):
    a, b = dent  # a U-shaped octagon: its barycenter lies in the notch, outside the polygon
    V = [(0, 0, 0), (3, 0, 0), (3, 3, 0), (b, 3, 0), (b, 1, 0), (a, 1, 0), (a, 3, 0), (0, 3, 0)]
    ref = lattice.planar("tri", 12, 12, edge_length=1.0)
    return PolyMesh(np.array(V, float), [list(range(8))]), ref.with_vertices(
        ref.vertices - ref.vertices.mean(0) + [1.5, 1.5, 0]
    )


def test_a_planar_simple_but_folded_input_is_returned_as_simple_faces():
    m, ref = _u_shape()
    res = optimize(m, ref, iterations=10)
    assert res.converged and res.iterations == 0
    assert res.message.endswith("and healthy (edges, band, simple faces): returned unchanged")
    h = res.solver["health"]["returned"]
    assert h["folds"] == 3 and h["failed"] == ["folds"] and h["bounds_ok"]
    assert res.solver["first_planar_iteration"] == 0


def test_a_self_intersecting_iterate_is_never_returned_for_a_simple_one():
    # the U 0.15 mean edges above its plane (outside the band): no point sees all its corners, and
    # the steps Eq. 9 takes cross its edges (measured: at the first step). Before the crossing test
    # joined the health rule, the planar crossed iterate was returned as the least non-planar one
    m, ref = _u_shape()
    res = optimize(m.with_vertices(m.vertices + [0, 0, 0.3]), ref, iterations=20)
    assert any("self-intersection" in h.get("unhealthy", []) for h in res.history)
    assert res.metrics.summary["n_self_intersecting"] == 0 and not res.converged
    h = res.solver["health"]["returned"]
    assert "self-intersection" not in h["failed"] and h["tier"] < 16
    assert "self-intersection" in res.solver["health"]["last"]["failed"]
    assert res.solver["health"]["last"]["tier"] >= 16


def test_a_planar_input_outside_the_band_is_moved_into_it():
    m = lattice.planar("hex", 4, 4)
    ref = lattice.planar("tri", 12, 12, edge_length=1.5)
    up = m.with_vertices(m.vertices + [0, 0, 0.2 * m.mean_edge_length])  # 0.2 mean edges above
    res = optimize(up, ref, iterations=30)
    assert res.iterations > 0 and "returned unchanged" not in res.message
    h0 = res.solver["health"]
    assert res.metrics.summary["closeness_max"] <= 0.05 + 1e-6
    assert h0["last"]["band"] <= 1.0 + 1e-9


# ------------------------------------------------------------------------ report
def test_the_report_accounts_for_the_time_and_the_weights(boosted):
    info = boosted.solver
    assert 0 < info["wall_time"] <= boosted.time
    assert info["band_boost"] == 1.0 and info["regularizer_fade"] == 1.0
    assert info["continuation"] is True and info["lm"] is True and info["max_step"] == 0.5
    assert all(v >= 0 for v in info["timing"].values())
    assert sum(info["timing"].values()) <= info["wall_time"]
    for h in boosted.history:
        assert all(v >= 0 for v in h["timing"].values()) and sum(h["timing"].values()) <= h["time"]
    assert sum(sum(h["timing"].values()) for h in boosted.history) == pytest.approx(
        sum(info["timing"].values())
    )


def test_log_lines_say_what_the_continuation_did_and_verbose_adds_the_iterations(caplog):
    m, ref = _mixed_3464()
    with caplog.at_level(logging.INFO, logger="polypat.optimize"):
        res = optimize(m, ref, iterations=12, tolerance=1e-4)
    k = next(i for i, h in enumerate(res.history) if h.get("planarity_weight"))
    p = res.history[k]["planarity_max"]
    assert f"planarity stalled at {p:.2e}: core weights x3" in caplog.messages
    assert not any(s.startswith("iteration ") for s in caplog.messages)
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="polypat.optimize"):
        res = optimize(m, ref, iterations=2, tolerance=1e-4, verbose=True)
    h = res.history[0]
    lines = [s for s in caplog.messages if s.startswith("iteration ")]
    assert len(lines) == 2 and lines[0].startswith(
        f"iteration 1: energy {h['energy']:.4e}, max planarity {h['planarity_max']:.3e}, "
        f"step {h['step']:.2e}, mu "
    )


def test_no_iterations_and_the_callback_s_view_of_each_iterate():
    m, ref = lifted(lattice.planar("hex", 4, 4), "mixed", grid=30)
    res = optimize(m, ref, iterations=0)
    assert res.message == "no iterations requested" and res.iterations == 0
    m, ref = lifted(lattice.planar("hex", 5, 5), "positive", grid=40)
    seen = []
    res = optimize(m, ref, iterations=60, callback=seen.append)
    assert [e["iteration"] for e in seen] == list(range(1, res.iterations + 1))
    # each entry carries that iterate's vertices in the user's frame: the returned one among them
    r = res.solver["returned_iteration"]
    assert r >= 1
    np.testing.assert_allclose(seen[r - 1]["vertices"], res.mesh.vertices, atol=1e-9)
    assert not np.allclose(seen[0]["vertices"], seen[r - 1]["vertices"])
    h = res.solver["health"]["last"]
    assert h["iteration"] == res.iterations and 0.3 < h["min_edge"] < 1.0


@pytest.mark.parametrize("reuse", [1, 2, 3])
def test_a_factorization_is_reused_for_reuse_factorization_iterations(reuse):
    # every step accepted at once here: one linear solve per iteration; a factorization serves its
    # own iteration and the next `reuse` ones through PCG (which converges well within its limit)
    m, ref = _mixed_3464()
    options = {"reuse_factorization": reuse, "reuse_min_unknowns": 0, "pcg_maxiter": 10000}
    res = optimize(m, ref, iterations=9, tolerance=1e-12, solver_options=options)
    assert res.iterations == 9 and not any(h["rejected_trials"] for h in res.history)
    n_fact = -(-9 // (reuse + 1))
    assert (res.solver["factorizations"], res.solver["pcg_solves"]) == (n_fact, 9 - n_fact)
    assert res.solver["pcg_iterations"] >= res.solver["pcg_solves"] > 0


def test_a_planar_healthy_input_with_no_step_to_take_is_converged():
    # planar in its plane, but a regularizer (Laplacian smoothing of the jittered lattice) asks for
    # more, so the input is no answer by itself; every step is then refused (longer than max_step)
    from polypat.optimization import DEFAULT_TERMS

    m = lattice.planar("hex", 4, 4)
    ref = lattice.planar("tri", 12, 12, edge_length=1.5)
    jitter = np.random.default_rng(0).normal(0, [0.05, 0.05, 0.0], m.vertices.shape)
    opts = {"max_step": 1e-9, "backtrack": 0, "mu0": 1e-3, "mu_max": 1e-3}
    terms = [(t, {}) for t in DEFAULT_TERMS] + [("laplacian", {})]
    res = optimize(
        m.with_vertices(m.vertices + jitter), ref, terms=terms, iterations=10, solver_options=opts
    )
    assert res.converged and res.iterations == 0
    assert res.message == "converged: max planarity 0.00e+00 < 1e-03 with no step to take"
    # outside the band, the same input is not healthy: the damping limit's message stays
    up = m.with_vertices(m.vertices + jitter + [0, 0, 0.3])
    res = optimize(up, ref, terms=terms, iterations=10, solver_options=opts)
    assert not res.converged and res.message.startswith("no step reduced the energy")
