"""The crossed random-effects logistic model (participant and stimulus intercepts), fitted as lme4's ``glmer`` does by
default: the Laplace approximation to the marginal likelihood (nAGQ = 1), maximised over the fixed effects and the two
standard deviations; numpy and scipy only.

    logit P(outcome) = Xβ + u_participant + v_stimulus,   u ~ N(0, σp²),  v ~ N(0, σs²)

Random effects in lme4's spherical form b = Λz, z ~ N(0, I), so an SD of 0 is an ordinary point.
The fixed effects' covariance is the inverse of the penalised information at the optimum (lme4's
``use.hessian = FALSE``), and tests are Wald z, as ``summary(glmer)`` prints them.
"""
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import linalg, optimize, stats
from scipy.special import expit

from .stats import ConfidenceInterval, NotComputable, TooFewClusters, _check_variation, _codes, design

LOGISTIC_VARIANCE = np.pi ** 2 / 3


@dataclass(frozen=True)
class MixedLogit:
    """Conditional (subject-specific) estimate: the rate for a typical participant on a typical stimulus."""

    logit_estimate: float
    logit_se: float
    pvalue: float
    sd_participant: float
    sd_stimulus: float
    deviance: float
    converged: bool
    method: str = ("crossed random-effects logistic model (participant, stimulus intercepts), Laplace "
                   "approximation as lme4::glmer, Wald z")

    @property
    def estimate(self) -> float:
        return float(expit(self.logit_estimate))

    def confidence_interval(self, confidence_level: float = 0.95) -> ConfidenceInterval:
        half = stats.norm.ppf(0.5 + confidence_level / 2) * self.logit_se
        return ConfidenceInterval(float(expit(self.logit_estimate - half)), float(expit(self.logit_estimate + half)))

    @property
    def odds_ratio(self) -> float:
        return float(np.exp(self.logit_estimate))

    def odds_ratio_interval(self, confidence_level: float = 0.95) -> ConfidenceInterval:
        half = stats.norm.ppf(0.5 + confidence_level / 2) * self.logit_se
        return ConfidenceInterval(float(np.exp(self.logit_estimate - half)), float(np.exp(self.logit_estimate + half)))

    @property
    def icc_participant(self) -> float:
        """Share of the latent (logit-scale) variance due to participants: σp² / (σp² + σs² + π²/3)."""
        return self.sd_participant ** 2 / (self.sd_participant ** 2 + self.sd_stimulus ** 2 + LOGISTIC_VARIANCE)

    @property
    def icc_stimulus(self) -> float:
        return self.sd_stimulus ** 2 / (self.sd_participant ** 2 + self.sd_stimulus ** 2 + LOGISTIC_VARIANCE)


class _Penalised:
    """H = ΛZᵀWZΛ + I, (P + S, P + S), kept as its blocks: the participant block is diagonal, so H is solved and its
    determinant taken through the S × S Schur complement (Cholesky) instead of the whole matrix."""

    def __init__(self, cross: np.ndarray, sd_p: float, sd_s: float):
        """cross : (P, S) float, the sum of the weights W of each participant's responses to each stimulus."""
        self.P = cross.shape[0]
        self.a = cross.sum(axis=1) * sd_p ** 2 + 1.0
        self.B = cross * (sd_p * sd_s)
        schur = np.diag(cross.sum(axis=0) * sd_s ** 2 + 1.0) - self.B.T @ (self.B / self.a[:, None])
        self.factor = linalg.cho_factor(schur, check_finite=False)

    def solve(self, right: np.ndarray) -> np.ndarray:
        """H⁻¹ right, for right (P + S,) or (P + S, k)."""
        r_p, r_s = right[:self.P], right[self.P:]
        a = self.a if right.ndim == 1 else self.a[:, None]
        x_s = linalg.cho_solve(self.factor, r_s - self.B.T @ (r_p / a), check_finite=False)
        return np.concatenate([(r_p - self.B @ x_s) / a, x_s])

    def logdet(self) -> float:
        return float(np.log(self.a).sum() + 2 * np.log(np.diag(self.factor[0])).sum())


class _Laplace:
    """The Laplace deviance of one data set, with the conditional modes kept between calls as a warm start."""

    def __init__(self, y: np.ndarray, X: np.ndarray, participant: np.ndarray, stimulus: np.ndarray):
        self.y, self.X = y, X
        self.p, self.s = participant, stimulus
        self.P, self.S = int(participant.max()) + 1, int(stimulus.max()) + 1
        self.z = np.zeros(self.P + self.S)

    def _penalised(self, W: np.ndarray, sd_p: float, sd_s: float) -> "_Penalised":
        cross = np.bincount(self.p * self.S + self.s, weights=W, minlength=self.P * self.S).reshape(self.P, self.S)
        return _Penalised(cross, sd_p, sd_s)

    def _eta(self, beta: np.ndarray, z: np.ndarray, sd_p: float, sd_s: float) -> np.ndarray:
        return self.X @ beta + sd_p * z[:self.P][self.p] + sd_s * z[self.P:][self.s]

    def _loglik(self, eta: np.ndarray, z: np.ndarray) -> float:
        return float(np.sum(self.y * eta - np.logaddexp(0, eta)) - 0.5 * z @ z)

    def mode(self, beta: np.ndarray, sd_p: float, sd_s: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(ẑ, W at ẑ, log-likelihood at ẑ) by Newton's method with step halving."""
        z = self.z.copy()
        eta = self._eta(beta, z, sd_p, sd_s)
        current = self._loglik(eta, z)
        for _ in range(50):
            mu = expit(eta)
            W = mu * (1 - mu)
            residual = self.y - mu
            gradient = np.concatenate([sd_p * np.bincount(self.p, residual, self.P),
                                       sd_s * np.bincount(self.s, residual, self.S)]) - z
            step = self._penalised(W, sd_p, sd_s).solve(gradient)
            for _ in range(30):
                trial = z + step
                eta_trial = self._eta(beta, trial, sd_p, sd_s)
                value = self._loglik(eta_trial, trial)
                if value >= current - 1e-10:
                    break
                step /= 2
            z, eta, improvement, current = trial, eta_trial, value - current, value
            if abs(improvement) < 1e-9 and np.max(np.abs(step)) < 1e-6:
                break
        mu = expit(eta)
        self.z = z
        return z, mu * (1 - mu), current

    def deviance(self, params: np.ndarray) -> float:
        beta, sd_p, sd_s = params[:-2], abs(params[-2]), abs(params[-1])
        _, W, loglik = self.mode(beta, sd_p, sd_s)
        return float(-2 * loglik + self._penalised(W, sd_p, sd_s).logdet())

    def covariance(self, params: np.ndarray) -> np.ndarray:
        """The fixed effects' covariance: the β block of the inverse penalised information."""
        beta, sd_p, sd_s = params[:-2], abs(params[-2]), abs(params[-1])
        z, W, _ = self.mode(beta, sd_p, sd_s)
        H = self._penalised(W, sd_p, sd_s)
        ZL = np.zeros((len(self.y), self.P + self.S))
        ZL[np.arange(len(self.y)), self.p] = sd_p
        ZL[np.arange(len(self.y)), self.P + self.s] = sd_s
        XtW = self.X.T * W
        cross = XtW @ ZL
        information = XtW @ self.X - cross @ H.solve(cross.T)
        return np.linalg.inv(information)


def mixed_logit(frame: pd.DataFrame, outcome: str = "outcome",
                side_covariate: str | None = "outcome_side") -> MixedLogit:
    """The crossed GLMM on one task's kept responses (columns participant, pair, outcome, the side covariate)."""
    participant, stimulus = _codes(frame.participant), _codes(frame.pair)
    if len(frame) == 0 or min(participant.max(), stimulus.max()) + 1 < 3:
        raise TooFewClusters("needs at least 3 participants and 3 stimuli")
    y = frame[outcome].to_numpy(dtype=float)
    _check_variation(y)
    X = design(frame, y, side_covariate)
    problem = _Laplace(y, X, participant, stimulus)
    rate = float(np.clip(y.mean(), 0.01, 0.99))
    start = np.concatenate([[np.log(rate / (1 - rate))], np.zeros(X.shape[1] - 1), [0.5, 0.5]])
    bounds = [(None, None)] * X.shape[1] + [(0.0, 10.0), (0.0, 10.0)]
    result = optimize.minimize(problem.deviance, start, method="L-BFGS-B", bounds=bounds,
                               options={"maxiter": 200})
    params = result.x
    covariance = problem.covariance(params)
    se = float(np.sqrt(covariance[0, 0]))
    estimate = float(params[0])
    if not np.isfinite(se) or se > 10 or abs(estimate) > 15:
        raise NotComputable(f"the model did not converge to a finite estimate (logit {estimate:.3g}, SE {se:.3g}): "
                            "the answers are (nearly) separated")
    pvalue = float(2 * stats.norm.sf(abs(estimate / se)))
    return MixedLogit(estimate, se, pvalue, float(params[-2]), float(params[-1]), float(result.fun),
                      bool(result.success))
