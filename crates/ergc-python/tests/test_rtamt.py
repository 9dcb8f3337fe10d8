"""ergc's rtamt semantics against rtamt itself (docs/semantics.md#the-rtamt-semantics): random
formulas over two signals with `iff` and `xor` nested among the Boolean and bounded temporal
operators, on random traces; the robustness `ergc.robustness(..., semantics="rtamt")` gives at
the first sample is rtamt 0.4.10's own offline discrete-time number. Where rtamt's is NaN — its
`∞ − ∞` in iff/xor over windows past the trace's end, where ergc gives 0 as the docs say — the
case is counted, not compared, and ergc's number must be a number."""

import random

import numpy as np

import ergc

rtamt = __import__("rtamt")  # pinned by ./test.sh; a missing install fails the test


def atom(r):
    return f"({r.choice(['a', 'b'])} {r.choice(['>', '<', '>=', '<='])} {round(r.uniform(-1, 1), 2)})"


def formula(r, depth):
    """A random formula in rtamt's spelling, iff and xor drawn twice as often as the others."""
    if depth == 0 or r.random() < 0.2:
        return atom(r)
    op = r.choice(["iff", "xor", "iff", "xor", "and", "or", "not", "always", "eventually"])
    if op == "not":
        return f"(not {formula(r, depth - 1)})"
    if op in ("always", "eventually"):
        lo = r.randint(0, 3)
        return f"({op}[{lo},{lo + r.randint(0, 3)}] {formula(r, depth - 1)})"
    return f"({formula(r, depth - 1)} {op} {formula(r, depth - 1)})"


def rtamt_robustness(text, t, a, b):
    import warnings

    warnings.filterwarnings("ignore", category=RuntimeWarning)  # rtamt's own ∞ − ∞
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("a", "float")
    spec.declare_var("b", "float")
    spec.spec = text
    spec.parse()
    return spec.evaluate({"time": list(t), "a": list(a), "b": list(b)})[0][1]


def test_rtamt_semantics_is_rtamt_on_random_iff_and_xor_formulas():
    from importlib.metadata import version

    assert version("rtamt") == "0.4.10"
    r = random.Random(7)
    compared, with_iff_or_xor, nan = 0, 0, 0
    for _ in range(300):
        n = r.randint(3, 12)
        t = np.arange(n, dtype=float)
        a = np.round([r.uniform(-2, 2) for _ in range(n)], 3)
        b = np.round([r.uniform(-2, 2) for _ in range(n)], 3)
        text = formula(r, 3)
        want = rtamt_robustness(text, t, a, b)
        got = ergc.robustness(text, t, {"a": a, "b": b}, semantics="rtamt")
        if np.isnan(want):
            nan += 1
            assert not np.isnan(got), text
            continue
        assert got == want or abs(got - want) <= 1e-12, f"{text} on a = {list(a)}, b = {list(b)}: ergc {got}, rtamt {want}"
        compared += 1
        with_iff_or_xor += "iff" in text or "xor" in text
    assert compared + nan == 300 and nan < 30 and with_iff_or_xor > 150, (compared, nan, with_iff_or_xor)


def test_the_comparison_sees_the_other_semantics_differ():
    # The check above can fail: ergc's own semantics gives another number for iff where both
    # sides hold (rtamt: −|ρ(φ) − ρ(ψ)|).
    t, a, b = np.arange(3.0), np.array([2.0, 2.0, 2.0]), np.array([0.5, 0.5, 0.5])
    text = "(a > 0) iff (b > 0)"
    assert ergc.robustness(text, t, {"a": a, "b": b}, semantics="rtamt") == rtamt_robustness(text, t, a, b) == -1.5
    assert ergc.robustness(text, t, {"a": a, "b": b}) != rtamt_robustness(text, t, a, b)
