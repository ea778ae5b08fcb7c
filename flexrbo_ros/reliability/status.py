"""Why a reliability method stopped: one status enum and one message table per family.

``status`` of a :class:`~flexrbo_ros.reliability.result.FormResult` is a
:class:`FormStatus`, that of a :class:`~flexrbo_ros.reliability.result.SamplingResult` a
:class:`SamplingStatus`. Both are :class:`enum.IntEnum`: they compare, sort and serialise
as the plain numbers they have always had (the JSON ``status`` field), and name them.

Every message is a template of its family's table (:data:`FORM_MESSAGES`,
:data:`SAMPLING_MESSAGES`) filled with the numbers of the run; the phrases a template
takes as a field (where a value was not finite, why a line search failed, ...) are in
the same table module, so each message is written once.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any

import numpy as np

__all__ = ["FormStatus", "SamplingStatus", "FORM_MESSAGES", "SAMPLING_MESSAGES", "form_message",
           "sampling_message"]


class FormStatus(IntEnum):
    """How a FORM search (paper Eq. 27) ended."""

    CONVERGED = 0
    MAX_ITERATIONS = 1
    BUDGET = 2
    NON_FINITE = 3
    LINE_SEARCH = 4
    ZERO_GRADIENT = 5
    STALLED = 6
    BEYOND_BETA_MAX = 7


class SamplingStatus(IntEnum):
    """How a sampling estimate of ``P_f`` (paper Eq. 26) ended."""

    CONVERGED = 0
    NON_FINITE = 3
    NOT_INFORMATIVE = 4
    COV_ABOVE_MAX = 5


#: FORM: one template per status
FORM_MESSAGES: dict[FormStatus, str] = {
    FormStatus.CONVERGED:
        "converged: |g(u*)|/scale = {g_rel:.2e} <= tol and 1 - |alpha.u*|/|u*| = {misalign:.2e} <= stationarity_tol",
    FormStatus.MAX_ITERATIONS:
        "maximum number of iterations ({max_iterations}) reached without convergence (|g|/|g(0)| = {g_rel:.2e}, "
        "1 - |alpha.u|/|u| = {misalign:.2e})",
    FormStatus.BUDGET:
        "evaluation budget exhausted{when}: the next call needs {npts} point(s), which would exceed "
        "max_evaluations={max_evaluations}; not converged",
    FormStatus.NON_FINITE:
        "limit state returned a non-finite value {where}; not converged",
    FormStatus.LINE_SEARCH:
        "line search failed at iteration {iteration}: {reason}, off the limit state (|g|/scale = {g_rel:.2e} > tol); "
        "not converged",
    FormStatus.ZERO_GRADIENT:
        "zero or non-finite gradient at iteration {iteration} ({scheme} differences, u={u}): the limit state does not "
        "vary here, so no design point can be found from this start; not converged",
    FormStatus.STALLED:
        "stalled on the limit state at iteration {iteration}: |g|/scale = {g_rel:.2e} <= tol, but 1 - |alpha.u|/|u| = "
        "{misalign:.2e} > stationarity_tol and the merit function no longer decreases (g is not smooth or is noisy "
        "here at the scale of fd_step, e.g. a kink); beta is that of the last iterate and may be inaccurate; "
        "not converged",
    FormStatus.BEYOND_BETA_MAX:
        "the design point lies beyond beta_max={beta_max:g} (|u| = {unorm:.3g}, its linearised estimate "
        "{hl_norm:.3g}): the reliability is {side} to within Phi(-beta_max) = {tail:.1e} under the linearisation "
        "of this search (FORM is local: a nearer design point elsewhere is not excluded); not converged",
}
#: FORM: the phrases its templates take as fields
FORM_PHRASES: dict[str, str] = {
    "first call": " before the first call",
    "mean point": "at the mean point u=0 (g(0)={g0})",
    "iterate": "at iteration {iteration} (u={u})",
    "no decrease": "no sufficient decrease of the merit function after {trials} trial steps",
    "short step": "the accepted step is shorter than step_tol={step_tol:g} (relative)",
    "best start": " (start {best} of {starts}: smallest |u*| of {converged} converged starts)",
    "no start": " (none of {starts} starts converged; primary start reported)",
}

#: sampling: one template per status, each around the estimate's own description
SAMPLING_MESSAGES: dict[SamplingStatus, str] = {
    SamplingStatus.CONVERGED: "{estimate}",
    SamplingStatus.NON_FINITE:
        "limit state returned {nonfinite} non-finite value(s); they were counted as failures (conservative). "
        "{estimate}",
    SamplingStatus.NOT_INFORMATIVE: "{estimate}{reason}; not converged",
    SamplingStatus.COV_ABOVE_MAX: "{estimate}, {reason}: not converged (more samples{remedy})",
}
#: sampling: the phrases its templates take as fields
SAMPLING_PHRASES: dict[str, str] = {
    "estimate": "{method}: {failures} failures in {samples} samples, {finding}",
    "cov": "coefficient of variation {cov:.3g}",
    "no rarer": "no {side} sample, so the coefficient of variation is infinite",
    "is cov": "{target} probability estimated with coefficient of variation {cov:.3g}",
    "no hit": "no sample fell in the {target} domain, so the estimate {p:g} and its interval carry no information "
              "(more samples, or a centre nearer the design point)",
    "underflow": "the weights of all {hits} samples in the {target} domain underflow to 0 (largest log-weight "
                 "{log_w:.4g}): the probability is below the smallest double",
    "few": "only {hits} sample(s) in the {target} domain (fewer than {min_hits}), too few to trust their variance",
    "above": "above max_cov {max_cov:g}",
    "or is": ", or importance sampling",
    "form centre": "FORM ({evaluations} runs, beta={beta:.4g}) then {message}",
    "unconverged centre": " (FORM did not converge: {form}; sampled around its last iterate)",
}


def vector_text(u: np.ndarray) -> str:
    """A point as the messages print it."""
    return np.array2string(np.asarray(u), precision=4)


def form_message(status: FormStatus, **fields: Any) -> str:
    """The message of ``status`` with its fields (see :data:`FORM_MESSAGES`)."""
    return FORM_MESSAGES[FormStatus(status)].format(**fields)


def form_phrase(name: str, **fields: Any) -> str:
    """A phrase of :data:`FORM_PHRASES` with its fields."""
    return FORM_PHRASES[name].format(**fields)


def sampling_message(status: SamplingStatus, **fields: Any) -> str:
    """The message of ``status`` with its fields (see :data:`SAMPLING_MESSAGES`)."""
    return SAMPLING_MESSAGES[SamplingStatus(status)].format(**fields)


def sampling_phrase(name: str, **fields: Any) -> str:
    """A phrase of :data:`SAMPLING_PHRASES` with its fields."""
    return SAMPLING_PHRASES[name].format(**fields)
