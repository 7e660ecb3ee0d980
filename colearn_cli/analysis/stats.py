"""Within-subject statistics on the field's libraries: paired differences with confidence
intervals (scipy.stats), the Friedman test (scipy.stats), and a linear mixed model with the
participant as a random effect and the order position as a fixed effect (statsmodels), so
that order effects are visible beside the condition effects.

The input is long data: one row per participant and block, with the condition, the block's
position in the participant's order, and the measured value.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Observation:
    """One measured block of one participant."""

    participant: str
    condition: str
    position: int  # where the block came in the participant's order, from 1
    value: float


@dataclass(frozen=True)
class PairedDifference:
    """Condition b minus condition a over the participants who have both."""

    a: str
    b: str
    n: int
    mean: float
    sd: float
    ci_low: float
    ci_high: float
    t: float
    p: float
    dz: float  # Cohen's d_z: mean difference over its standard deviation (paired)


@dataclass(frozen=True)
class FriedmanResult:
    statistic: float
    p: float
    n: int  # participants with every condition
    k: int  # conditions


@dataclass(frozen=True)
class Term:
    name: str
    estimate: float
    se: float
    ci_low: float
    ci_high: float
    p: float


@dataclass(frozen=True)
class MixedModelResult:
    """value ~ condition + position, random intercept per participant (REML)."""

    reference: str  # the condition the others are compared with
    terms: tuple[Term, ...]
    participant_variance: float
    residual_variance: float
    n_obs: int
    n_participants: int
    converged: bool

    def term(self, name: str) -> Term:
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(name)


def participant_means(obs: Sequence[Observation]) -> dict[str, dict[str, float]]:
    """Per participant, the mean value of each condition (over its blocks); NaN values skipped."""
    acc: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for o in obs:
        if o.value == o.value:
            acc[o.participant][o.condition].append(o.value)
    return {p: {c: sum(v) / len(v) for c, v in by.items()} for p, by in acc.items()}


def paired_difference(
    a: str, b: str, xa: Sequence[float], xb: Sequence[float], confidence: float = 0.95
) -> PairedDifference:
    """The paired t-test of b - a with its confidence interval (scipy.stats.ttest_rel)."""
    from scipy import stats

    n = len(xa)
    diffs = [y - x for x, y in zip(xa, xb)]
    mean = sum(diffs) / n if n else math.nan
    sd = math.sqrt(sum((d - mean) ** 2 for d in diffs) / (n - 1)) if n > 1 else math.nan
    if n < 2:
        return PairedDifference(a, b, n, mean, sd, math.nan, math.nan, math.nan, math.nan, math.nan)
    if sd == 0:  # every participant differs by the same amount: no error to test against
        p = 1.0 if mean == 0 else 0.0
        t = 0.0 if mean == 0 else math.copysign(math.inf, mean)
        dz = 0.0 if mean == 0 else math.copysign(math.inf, mean)
        return PairedDifference(a, b, n, mean, 0.0, mean, mean, t, p, dz)
    res = stats.ttest_rel(xb, xa)
    ci = res.confidence_interval(confidence_level=confidence)
    return PairedDifference(
        a,
        b,
        n,
        mean,
        sd,
        float(ci.low),
        float(ci.high),
        float(res.statistic),
        float(res.pvalue),
        mean / sd,
    )


def paired_differences(
    obs: Sequence[Observation], conditions: Sequence[str], confidence: float = 0.95
) -> list[PairedDifference]:
    """Every pair of conditions (b - a, in the given order), on participant means."""
    means = participant_means(obs)
    out = []
    for a, b in itertools.combinations(conditions, 2):
        both = [m for m in means.values() if a in m and b in m]
        out.append(paired_difference(a, b, [m[a] for m in both], [m[b] for m in both], confidence))
    return out


def friedman(obs: Sequence[Observation], conditions: Sequence[str]) -> FriedmanResult | None:
    """Friedman's rank test over the participants with every condition (scipy.stats);
    None with fewer than three conditions (use the paired difference) or two participants."""
    from scipy import stats

    if len(conditions) < 3:
        return None
    means = participant_means(obs)
    complete = [m for m in means.values() if all(c in m for c in conditions)]
    if len(complete) < 2:
        return None
    columns = [[m[c] for m in complete] for c in conditions]
    if all(len(set(row)) == 1 for row in zip(*columns)):  # every participant tied throughout
        return FriedmanResult(0.0, 1.0, len(complete), len(conditions))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = stats.friedmanchisquare(*columns)
    return FriedmanResult(float(res.statistic), float(res.pvalue), len(complete), len(conditions))


def mixed_model(
    obs: Sequence[Observation], conditions: Sequence[str], reference: str | None = None
) -> MixedModelResult | None:
    """value ~ C(condition) + position with a random intercept per participant (statsmodels
    MixedLM, REML). None when there is too little data to fit (fewer than three participants,
    or no variation)."""
    import numpy as np
    import pandas as pd
    import statsmodels.formula.api as smf

    rows = [o for o in obs if o.value == o.value]
    participants = {o.participant for o in rows}
    if len(participants) < 3 or len({o.value for o in rows}) < 2:
        return None
    ref = reference or conditions[0]
    df = pd.DataFrame(
        {
            "participant": [o.participant for o in rows],
            "condition": pd.Categorical([o.condition for o in rows], categories=list(conditions)),
            "position": [float(o.position) for o in rows],
            "value": [float(o.value) for o in rows],
        }
    )
    formula = f"value ~ C(condition, Treatment({ref!r})) + position"
    if df["position"].nunique() < 2:
        formula = f"value ~ C(condition, Treatment({ref!r}))"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            fit = smf.mixedlm(formula, df, groups=df["participant"]).fit(reml=True)
        except (np.linalg.LinAlgError, ValueError):
            return None
        # a singular fit's covariance has negative diagonal entries: its standard errors are
        # NaN (said in the summary), not a RuntimeWarning on the researcher's screen
        ci = fit.conf_int()
        bse, pvalues = fit.bse_fe, fit.pvalues
    terms = []
    for name in fit.fe_params.index:
        label = name
        if name.startswith("C(condition"):
            label = name.split("[T.")[-1].rstrip("]")
        terms.append(
            Term(
                label,
                float(fit.fe_params[name]),
                float(bse[name]),
                float(ci.loc[name, 0]),
                float(ci.loc[name, 1]),
                float(pvalues[name]),
            )
        )
    return MixedModelResult(
        ref,
        tuple(terms),
        float(fit.cov_re.iloc[0, 0]),
        float(fit.scale),
        len(df),
        len(participants),
        bool(fit.converged),
    )


@dataclass(frozen=True)
class WithinTests:
    """What a within-subject comparison of one measure gives."""

    pairs: tuple[PairedDifference, ...]
    friedman: FriedmanResult | None
    mixed: MixedModelResult | None


def within_tests(
    obs: Sequence[Observation],
    conditions: Sequence[str],
    *,
    confidence: float = 0.95,
    with_mixed: bool = True,
) -> WithinTests:
    return WithinTests(
        tuple(paired_differences(obs, conditions, confidence)),
        friedman(obs, conditions),
        mixed_model(obs, conditions) if with_mixed else None,
    )
