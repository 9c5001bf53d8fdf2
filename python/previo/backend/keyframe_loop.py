"""The one keyframe loop of the back-end, shared by `Vio` and the pipeline (docs/backend.md, "The keyframe
loop"): the smoother built by `make_smoother` (its one construction point), each keyframe added with the
IMU preintegrated since the previous one and its observations whitened through the lens distortion,
zero-velocity keyframes at rest and their release at a motion onset, the frames between keyframes refined
against the window (or IMU-propagated), and every online estimate handed to a callback as it is made.

The loop uses only this API of the smoother, so any smoother class offering it can be built by
`make_smoother`: initialize(t_s, x0, P0, ids, uv, W), add_keyframe(t_s, pim, ids, uv, W, stationary=) ->
update (.report, .reset), latest (.x), history(), causal_history(), latest_covariance(),
refine_frame(pim, ids, uv, W) -> (.x, .covariance), release_stationary(t_s) -> count, num_resets; of the
incremental smoother also num_keyframes and converge(max_passes, tol) (its memory bound and final MAP).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from previo._core import FixedLagOptions, FixedLagSmoother, IncrementalOptions, IncrementalSmoother, KeyframeState
from previo.backend.keyframes import ImuStream, pixel_whitening
from previo.backend.standstill import interval_at_rest, median_disparity
from previo.imu import PreintegratedImu


@dataclass
class OnlineEstimate:
    t_ns: int
    x: KeyframeState                 # the estimate of this frame from the measurements up to it
    # 9x9 covariance of [dphi, dp, dv]: a refined frame's, or a keyframe's marginal in the window right
    # after its update (when the loop is asked for it); None when not computed or the window is singular
    covariance: np.ndarray | None
    keyframe: bool


@dataclass
class StandstillSettings:
    """Zero-velocity keyframes at rest (docs/backend.md, "Standstill and motion onset")."""
    acc_dev: float          # mean specific force within this of R_WB^T (0, 0, g) + b_a [m/s^2]
    gyro_dev: float         # mean rate within this of b_g [rad/s]
    disparity_px: float     # median track motion since the still stretch began below this [px]
    min_features: int       # shared tracks needed for the disparity test
    onset_lookback_s: float  # zero-velocity factors released this far back at a motion onset


def smoother_options(window: int, max_iterations: int, marginalize_landmarks: bool = True,
                     max_speed: float | None = None, zero_velocity_sigma: float | None = None) -> FixedLagOptions:
    """The smoother's options (FixedLagOptions); None keeps the default."""
    o = FixedLagOptions()
    o.window = int(window)
    o.marginalize_landmarks = bool(marginalize_landmarks)
    o.solver.max_iterations = int(max_iterations)
    if max_speed is not None:
        o.max_speed = max_speed
    if zero_velocity_sigma is not None:
        o.zero_velocity_sigma = zero_velocity_sigma
    return o


def incremental_options(zero_velocity_sigma: float | None = None, report_keyframes: int | None = None,
                        relinearize_threshold: float = 0.01, passes: int = 2) -> IncrementalOptions:
    """The options of the incremental smoother over the whole run (IncrementalOptions,
    docs/incremental_smoothing.md; report_keyframes: the consistency monitor's window); None keeps the
    default. The online estimate asks for a tighter relinearization than the C++ default (0.05, one pass):
    the new keyframe is relinearized within its own update (V1_01 track file, online ATE 2.71 instead of
    3.17 cm, docs/pipeline.md "Smoother")."""
    o = IncrementalOptions()
    o.relinearize_threshold = float(relinearize_threshold)
    o.passes = int(passes)
    if zero_velocity_sigma is not None:
        o.zero_velocity_sigma = zero_velocity_sigma
    if report_keyframes is not None:
        o.report_keyframes = int(report_keyframes)
    return o


def make_smoother(vision, options: FixedLagOptions | IncrementalOptions, initial_span_s: float = 0.0):
    """The one place a smoother is built, by the kind of its options: the fixed-lag window
    (FixedLagOptions; initial_span_s: the span before its first marginalization, set on `options`) or the
    incremental smoother over the whole run (IncrementalOptions; it marginalizes nothing)."""
    if isinstance(options, IncrementalOptions):
        return IncrementalSmoother(vision, options)
    options.initial_span_s = float(initial_span_s)
    return FixedLagSmoother(vision, options)


def _finish(sm) -> tuple[list[KeyframeState], list[KeyframeState]]:
    """(smoothed, causal) states of a smoother's keyframes; the incremental smoother is first relinearized
    to convergence, so that its smoothed states are the MAP of its run (IncrementalSmoother.converge)."""
    if isinstance(sm, IncrementalSmoother):
        sm.converge(5, 1e-6)
    return [_copy(h.x) for h in sm.history()], [_copy(h.x) for h in sm.causal_history()]


def _copy(x) -> KeyframeState:
    """A KeyframeState detached from the smoother (`latest` is a view into its window, which changes)."""
    return KeyframeState(np.array(x.R), np.array(x.p), np.array(x.v), np.array(x.bias_acc), np.array(x.bias_gyro))


class KeyframeLoop:
    """One smoother run at a time over an IMU stream.

    imu: ImuStream; params: previo.ImuParams; vision: VisionOptions; options: FixedLagOptions (see
    smoother_options) or IncrementalOptions (incremental_options), which choose the smoother; camera / focal: a previo.datasets.CameraModel whose distortion turns the pixel
    noise into per-observation whitening (pixel_whitening), or None for isotropic noise in normalized
    coordinates; standstill: zero-velocity keyframes (None: never); on_estimate(OnlineEstimate): every
    online estimate as it is made; keyframe_covariance: give keyframe estimates their marginal covariance;
    event(t_ns, kind, message): the loop's events (standstill, motion_onset, inconsistent, smoother_reset,
    refine_skipped, smoother_restart); max_keyframes: with the incremental smoother (IncrementalOptions), a
    run with more keyframes continues in a new smoother from the latest estimate and its marginal, which
    bounds the memory (docs/pipeline.md, "Smoother")."""

    def __init__(self, imu: ImuStream, params, vision, options: FixedLagOptions | IncrementalOptions, camera=None,
                 focal: float = 1.0,
                 standstill: StandstillSettings | None = None,
                 on_estimate: Callable[[OnlineEstimate], None] | None = None, keyframe_covariance: bool = False,
                 event: Callable[[int, str, str], None] | None = None, max_keyframes: int = 1000):
        self.imu, self.params, self.vision, self.options = imu, params, vision, options
        self.max_keyframes = int(max_keyframes)
        self._done: tuple[list[KeyframeState], list[KeyframeState]] = ([], [])  # finished parts of a full run
        self.camera, self.focal = camera, float(focal)
        self.standstill = standstill
        self.on_estimate = on_estimate
        self.keyframe_covariance = keyframe_covariance
        self.event = event or (lambda t, kind, message: None)
        self.smoother: FixedLagSmoother | IncrementalSmoother | None = None
        self.update_time_s: list[float] = []  # wall time of each add_keyframe (solve + marginalization)
        self.reports: list = []
        # Until the smoother changes: the latest keyframe's copy, and the last preintegration from it,
        # (t_ns, pim) (the pipeline propagates to a frame for the front-end, then refines or adds it).
        self._latest: KeyframeState | None = None
        self._pim: tuple[int, PreintegratedImu] | None = None

    # ----------------------------------------------------------------------------------------------
    def start(self, t_ns: int, x0: KeyframeState, P0: np.ndarray, ids: np.ndarray, xn: np.ndarray,
              initial_span_s: float = 0.0, at_rest: bool = False, monitor=None) -> None:
        """A new smoother run from the first keyframe (state x0, prior covariance P0 15x15). at_rest: the
        run starts a still stretch (a standstill initialization); monitor: an object whose
        update(t_ns, final_cost, observations) returns a warning or None after each keyframe."""
        sm = self.smoother = make_smoother(self.vision, self.options, initial_span_s)
        self._done = ([], [])
        self.monitor = monitor
        sm.initialize(t_ns * 1e-9, x0, np.asarray(P0, float), ids, xn, self.whitening(xn))
        self._changed()
        self.t_kf, self.last_kf = int(t_ns), (int(t_ns), ids, xn)  # last_kf, still_anchor: (t_ns, ids, xn)
        self.still_anchor = self.last_kf if at_rest and self.standstill is not None else None
        self.refine_failed = False  # the window's covariance was singular once (one event per keyframe)
        self._emit_keyframe(t_ns)

    @property
    def latest(self) -> KeyframeState:
        """The latest keyframe's estimate (a copy, made once per smoother update)."""
        if self._latest is None:
            sm = self._sm()
            self._latest = _copy(sm.latest.x)
        return self._latest

    def _changed(self) -> None:
        """The smoother's window changed: the latest keyframe's copy and its preintegration are stale."""
        self._latest, self._pim = None, None

    def _preintegrated(self, t_ns: int) -> PreintegratedImu:
        """The IMU from the latest keyframe to t_ns at its bias (the last one is kept)."""
        if self._pim is None or self._pim[0] != t_ns:
            x = self.latest
            self._pim = (t_ns, self.imu.preintegrate(self.params, self.t_kf, t_ns, x.bias_acc, x.bias_gyro))
        return self._pim[1]

    def whitening(self, xn: np.ndarray) -> np.ndarray | None:
        """Per-observation whitening: the pixel noise through the lens distortion (None: no camera)."""
        return None if self.camera is None else pixel_whitening(self.camera, self.focal, xn)

    def propagate(self, t_ns: int) -> KeyframeState:
        """The latest keyframe's estimate IMU-propagated to t_ns."""
        x = self.latest
        if t_ns == self.t_kf:
            return x
        R, p, v = self._preintegrated(t_ns).predict(x.R, x.p, x.v, x.bias_acc, x.bias_gyro)  # as ImuStream.propagate
        return KeyframeState(R, p, v, x.bias_acc, x.bias_gyro)

    # ----------------------------------------------------------------------------------------------
    def add_keyframe(self, t_ns: int, ids: np.ndarray, xn: np.ndarray):
        """Adds a keyframe (zero-velocity when at rest; a motion onset releases the last ones); returns the
        smoother's update. Raises the smoother's ValueError / RuntimeError."""
        sm = self._sm()
        still = self._at_rest(t_ns, ids, xn)
        pim = self._preintegrated(t_ns)
        start = time.perf_counter()
        try:
            up = sm.add_keyframe(t_ns * 1e-9, pim, ids, xn, self.whitening(xn), stationary=still)
        finally:
            self._changed()
        self.update_time_s.append(time.perf_counter() - start)
        self.reports.append(up.report)
        if not still and self.still_anchor is not None and self.standstill is not None:  # motion onset: the last
            back = self.standstill.onset_lookback_s  # keyframes may have moved
            released = sm.release_stationary(t_ns * 1e-9 - back)
            self._changed()
            self.event(t_ns, "motion_onset", f"after {(t_ns - self.still_anchor[0]) * 1e-9:.2f} s at rest; zero-velocity "
                       f"factors of {released} keyframe(s) of the last {back} s released")
        if still and self.still_anchor is None:
            self.still_anchor = self.last_kf
            self.event(t_ns, "standstill", "at rest (IMU and tracks): zero-velocity factors")
        elif not still:
            self.still_anchor = None
        if self.monitor is not None and (warning := self.monitor.update(t_ns, up.report.final_cost, len(ids))):
            self.event(t_ns, "inconsistent", warning)
        if up.reset:
            self.event(t_ns, "smoother_reset", f"divergence reset of the window ({up.report.message or up.report.status})")
        self.t_kf, self.last_kf = int(t_ns), (int(t_ns), ids, xn)
        self.refine_failed = False
        self._emit_keyframe(t_ns)
        if isinstance(sm, IncrementalSmoother) and sm.num_keyframes >= self.max_keyframes:
            self._restart(t_ns, ids, xn)
        return up

    def _restart(self, t_ns: int, ids: np.ndarray, xn: np.ndarray) -> None:
        """A new incremental smoother from the latest keyframe, its estimate and marginal as the prior; the
        finished part keeps its final estimates (converged first)."""
        sm = self._sm()
        assert isinstance(sm, IncrementalSmoother)  # only the incremental smoother restarts
        hist, causal = _finish(sm)
        x, P = self.latest, np.array(sm.latest_covariance())
        self._done[0].extend(hist[:-1])  # the latest keyframe starts the next part
        self._done[1].extend(causal[:-1])
        fresh = make_smoother(self.vision, self.options)
        fresh.initialize(t_ns * 1e-9, x, 0.5 * (P + P.T), ids, xn, self.whitening(xn))
        self.smoother = fresh
        self._changed()
        self.event(t_ns, "smoother_restart", f"{sm.num_keyframes} keyframes in the incremental smoother: it continues "
                   "in a new one from the latest estimate and its marginal (landmarks seen before are not tied to "
                   "the new part)")

    def frame(self, t_ns: int, ids: np.ndarray, xn: np.ndarray, refine: bool = True) -> OnlineEstimate:
        """The online estimate of a frame between keyframes, handed to on_estimate: the IMU prediction from
        the latest keyframe refined against the frame's observations of the window's points
        (docs/backend.md, "The online estimate"), or the plain prediction when not `refine` or when the
        window's covariance is singular (event refine_skipped). Raises the smoother's ValueError."""
        x, cov = None, None
        if refine and t_ns != self.t_kf:
            try:
                r = self._sm().refine_frame(self._preintegrated(t_ns), ids, xn, self.whitening(xn))
                x, cov = _copy(r.x), np.array(r.covariance)
            except RuntimeError as e:
                if not self.refine_failed:
                    self.event(t_ns, "refine_skipped", f"frames are IMU-propagated until the next keyframe: {e}")
                    self.refine_failed = True
        est = OnlineEstimate(int(t_ns), self.propagate(t_ns) if x is None else x, cov, False)
        if self.on_estimate is not None:
            self.on_estimate(est)
        return est

    # ----------------------------------------------------------------------------------------------
    def close(self) -> tuple[list[KeyframeState], list[KeyframeState]]:
        """Ends the run: (smoothed, causal) states of its keyframes (history(), causal_history()). The
        incremental smoother is first relinearized to convergence, so that the smoothed states are the
        MAP of the whole run (IncrementalSmoother.converge)."""
        sm, self.smoother = self._sm(), None
        self._changed()
        hist, causal = _finish(sm)
        done, self._done = self._done, ([], [])
        return done[0] + hist, done[1] + causal

    def num_resets(self) -> int:
        return self._sm().num_resets

    def covariance(self) -> np.ndarray | None:
        """The latest keyframe's 15x15 marginal covariance (None: the window is singular)."""
        try:
            return np.array(self._sm().latest_covariance())
        except RuntimeError:  # singular window (marginalCovariance says so)
            return None

    def _sm(self) -> FixedLagSmoother | IncrementalSmoother:
        if self.smoother is None:
            raise RuntimeError("KeyframeLoop: no smoother run (start() first)")
        return self.smoother

    def _emit_keyframe(self, t_ns: int) -> None:
        if self.on_estimate is None:
            return
        cov = self.covariance() if self.keyframe_covariance else None
        self.on_estimate(OnlineEstimate(int(t_ns), self.latest, None if cov is None else cov[:9, :9], True))

    def _at_rest(self, t_ns: int, ids: np.ndarray, xn: np.ndarray) -> bool:
        """Whether the body is at rest at this keyframe: the IMU since the last keyframe looks at rest and
        the tracks have not moved since the still stretch began (docs/backend.md, "Standstill and motion
        onset")."""
        st = self.standstill
        if st is None:
            return False
        x = self._sm().latest.x
        acc, gyro, _ = self.imu.samples(self.t_kf, t_ns)
        if not interval_at_rest(acc, gyro, x.R, x.bias_acc, x.bias_gyro, self.params.gravity, st.acc_dev, st.gyro_dev):
            return False
        for ref in (self.still_anchor, self.last_kf):
            if ref is None:
                continue
            d, n = median_disparity(ref[1], ref[2], ids, xn)
            if n >= st.min_features:
                return d * self.focal < st.disparity_px
        return False
