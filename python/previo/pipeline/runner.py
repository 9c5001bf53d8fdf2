"""The VIO loop (docs/pipeline.md): frames in time order -> keyframes with the IMU preintegrated between
them -> initialization (standstill, else the closed form of previo.init) -> fixed-lag smoother (with
zero-velocity keyframes at rest) -> the online estimate of every frame (a keyframe's right after its
update, the others refined against the window's points; docs/backend.md, "The online estimate") and the
keyframe trajectory.

Tracking loss: a keyframe with fewer than tracking.min_features observations (or a black / frozen frame)
is not given to the smoother; frames are IMU-propagated from the last keyframe for at most
tracking.max_imu_only_s, then the smoother is closed and re-initialized at the next usable frame, with
position and yaw (unobservable: gauge) taken from the last estimate. An IMU gap longer than
tracking.max_imu_gap_s also re-initializes: the zero-order hold across it is no measurement. Each
smoother run between (re-)initializations is a segment.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from previo.backend import (
    FixedLagOptions,
    ImuStream,
    IncrementalOptions,
    KeyframeLoop,
    KeyframeState,
    OnlineEstimate,
    StandstillSettings,
    incremental_options,
    smoother_options,
    vision_options,
)
from previo.datasets.imu import ImuData
from previo.datasets.tracks import Tracks
from previo.init import (
    InitStatus,
    detect_standstill,
    initialize_in_motion,
    refine_window,
    standstill_init,
    yaw_alignment,
)
from previo.pipeline.config import PipelineConfig
from previo.pipeline.imu_screen import prepare_imu
from previo.pipeline.monitor import ConsistencyMonitor
from previo.pipeline.reinit import CarriedReference, carry_reference
from previo.pipeline.signals import stop_on_signals
from previo.pipeline.sources import FrameInput
from previo.pipeline.validate import check_imu_gap_setting


class PipelineStop(RuntimeError):
    """A stage failed: the run stops, what was estimated before is kept."""


class FrameStatus(str, Enum):
    """How a frame was posed: TRACKING, a keyframe solved by the smoother or a frame refined against its
    points; IMU_ONLY, tracking lost, IMU-propagated from the last keyframe. A str (frames.csv holds the value)."""

    TRACKING = "tracking"
    IMU_ONLY = "imu_only"


class StepOutcome(str, Enum):
    """What one input frame came to (the run's frame counts, run.json "frames")."""

    POSED = "posed"
    NO_IMU = "no_imu"
    UNINITIALIZED = "uninitialized"
    LOST = "lost"


@dataclass
class FrameEstimate:
    t_ns: int
    status: FrameStatus
    keyframe: bool
    segment: int
    anchor: int  # keyframe index within the segment the pose is propagated from
    causal: KeyframeState  # the online estimate at this frame
    # 9x9 covariance of the online estimate's [dphi, dp, dv] for a refined frame (None otherwise)
    covariance: np.ndarray | None = None


@dataclass
class Segment:
    t0_ns: int
    method: str  # "standstill" or "in-motion", and "re-" for re-initializations
    keyframe_t_ns: list = field(default_factory=list)
    causal: list = field(default_factory=list)  # KeyframeState right after each update
    smoothed: list = field(default_factory=list)  # fixed-lag estimates when the segment closed
    resets: int = 0  # divergence resets inside the smoother


@dataclass
class RunResult:
    frames: list  # FrameEstimate per frame with a pose
    segments: list  # Segment per (re-)initialization
    events: list  # dicts t_ns, kind, message
    timing: list  # per processed frame: (t_ns, load_ms, frontend_ms, backend_ms, total_ms)
    counts: dict  # frames: processed, posed, uninitialized, lost, no_imu, skipped (black/frozen)
    stopped: str | None  # message when the run stopped early
    wall_s: float
    data_s: float  # sensor time processed
    imu_params: object = None
    cpu_s: float = float("nan")  # process CPU time of the loop (every thread: decoding prefetch included)

    @property
    def realtime_factor(self) -> float:
        return self.data_s / self.wall_s if self.wall_s > 0 else float("nan")

    @property
    def realtime_factor_cpu(self) -> float:
        """Sensor time over CPU time: the real-time factor on one core of an otherwise idle machine."""
        return self.data_s / self.cpu_s if self.cpu_s > 0 else float("nan")




class Pipeline:
    """Runs one dataset: imu (previo.datasets.ImuData), calibration (with T_BC and the camera),
    imu_params (previo.ImuParams), config (PipelineConfig); log(message) receives the log lines."""

    def __init__(self, imu: ImuData, calibration, imu_params, config: PipelineConfig | None = None,
                 log: Callable[[str], None] | None = None):
        self.cfg = config or PipelineConfig()
        imu, self._imu_events = prepare_imu(imu, self.cfg.tracking.max_imu_gap_s, log)
        self.imu_data = imu
        self.imu = ImuStream(imu.t_ns, imu.acc, imu.gyro)
        self.params = imu_params
        self.calibration = calibration
        b = self.cfg.backend
        focal = self.focal = float(calibration.camera.intrinsics[0])
        self.vision = vision_options(calibration.T_BC, b.pixel_sigma / focal, b.model, b.loss, b.loss_threshold,
                                     b.min_parallax_deg)
        self.options: FixedLagOptions | IncrementalOptions
        if b.smoother == "full":
            self.options = incremental_options(self.cfg.tracking.zero_velocity_sigma, report_keyframes=b.window)
        else:
            self.options = smoother_options(b.window, b.max_iterations, max_speed=b.max_speed,
                                            zero_velocity_sigma=self.cfg.tracking.zero_velocity_sigma)
        trk, ini = self.cfg.tracking, self.cfg.init
        self.standstill = StandstillSettings(ini.standstill_acc_dev, ini.standstill_gyro_dev, trk.still_disparity_px,
                                             trk.min_features, trk.onset_lookback_s) if trk.zero_velocity else None
        self.log = log or (lambda m: None)
        dt = np.diff(imu.t_ns)
        check_imu_gap_setting(dt, self.cfg.tracking.max_imu_gap_s)
        big = np.flatnonzero(dt * 1e-9 > self.cfg.tracking.max_imu_gap_s)
        self._gaps = [(int(imu.t_ns[i]), int(imu.t_ns[i + 1])) for i in big]
        for a, b_ in self._gaps:
            self.log(f"imu: gap of {(b_ - a) * 1e-9:.3f} s after t = {a} ns")
        self.on_estimate: Callable[[FrameEstimate], None] | None = None
        self._reset_state()

    # ----------------------------------------------------------------------------------------------
    def _reset_state(self):
        # the back-end's keyframe loop: its smoother runs from each (re-)initialization to the segment's end
        self.loop = KeyframeLoop(self.imu, self.params, self.vision, self.options, self.calibration.camera, self.focal,
                                 self.standstill, on_estimate=self._on_estimate, event=self.event,
                                 max_keyframes=self.cfg.backend.full_max_keyframes)
        self.segment: Segment | None = None
        self.segments: list[Segment] = []
        self.frames: list[FrameEstimate] = []
        self.events: list[dict] = []
        self.buffer: list[FrameInput] = []
        self.reference: KeyframeState | None = None  # gauge (position, yaw) for a re-initialization
        self.reference_t: int = 0  # its time
        self.lost_since: int | None = None

    def bias_gyro(self) -> np.ndarray:
        return np.array(self.loop.latest.bias_gyro) if self.loop.smoother is not None else np.zeros(3)

    def camera_pose(self, t_ns: int) -> np.ndarray | None:
        """T_WC at t_ns: the latest smoothed keyframe propagated by the IMU, through T_BC (the front-end's pose
        for re-observing old landmarks); None before an initialization, while tracking is lost, and where the
        IMU does not cover t_ns."""
        if self.loop.smoother is None or self.lost_since is not None or not (self.imu.t[0] <= t_ns <= self.imu.t[-1]):
            return None
        t_kf = self.loop.t_kf
        if t_ns < t_kf or any(t_kf <= a < t_ns for a, _ in self._gaps):
            return None
        x = self.loop.propagate(t_ns)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = x.R, x.p
        return T @ np.asarray(self.calibration.T_BC, float)

    def event(self, t_ns: int, kind: str, message: str) -> None:
        self.events.append({"t_ns": int(t_ns), "kind": kind, "message": message})
        self.log(f"t = {(t_ns - (self.t_first or t_ns)) * 1e-9:8.3f} s: {kind}: {message}")

    # ----------------------------------------------------------------------------------------------
    def run(self, source, progress: Callable[[FrameInput, float], None] | None = None,
            on_estimate: Callable[[FrameEstimate], None] | None = None) -> RunResult:
        """Processes every FrameInput of `source`; progress(frame, realtime_factor) after each;
        on_estimate(FrameEstimate) with each frame's online estimate as soon as it is made (what a
        controller would be fed). SIGINT and SIGTERM stop it between two frames
        (previo.pipeline.signals)."""
        self.on_estimate = on_estimate
        with stop_on_signals() as self._stop:
            return self._run(source, progress)

    def _run(self, source, progress) -> RunResult:
        import cv2

        cv2.setRNGSeed(0)  # RANSAC in the front-end: deterministic runs
        self._reset_state()
        self.events.extend(self._imu_events)
        counts = {"processed": 0, "posed": 0, "uninitialized": 0, "lost": 0, "no_imu": 0, "skipped": 0}
        timing = []
        stopped = None
        self.t_first = None
        start, cpu_start = time.perf_counter(), time.process_time()
        t_last = None
        it = iter(source)
        while True:
            if self._stop.reason is not None:
                stopped = self._stop.reason
                self.event(t_last or 0, "stopped", stopped)
                break
            try:
                fr = next(it)
            except StopIteration:
                break
            except (ValueError, RuntimeError, OSError, cv2.error) as e:  # a frame could not be read or tracked
                stopped = f"frame source failed after {counts['processed']} frames: {e}"
                break
            except KeyboardInterrupt:
                stopped = "interrupted"
                break
            if self.t_first is None:
                self.t_first = fr.t_ns
            t_last = fr.t_ns
            counts["processed"] += 1
            if "black" in fr.flags or "frozen" in fr.flags:
                counts["skipped"] += 1
            b_start = time.perf_counter()
            try:
                status = self._step(fr)
            except PipelineStop as e:
                stopped = str(e)
                self.event(fr.t_ns, "stopped", stopped)
                break
            except KeyboardInterrupt:
                stopped = "interrupted"
                break
            except Exception as e:  # noqa: BLE001 - a bug must not lose the run: stop, keep what exists
                self.log("internal error:\n" + traceback.format_exc())
                stopped = f"internal error at t = {fr.t_ns} ns: {type(e).__name__}: {e}"
                break
            b_ms = (time.perf_counter() - b_start) * 1e3
            counts[status.value] = counts.get(status.value, 0) + 1
            load = fr.load_ms if np.isfinite(fr.load_ms) else 0.0
            timing.append((fr.t_ns, fr.load_ms, fr.frontend_ms, b_ms,
                           load + (fr.frontend_ms if np.isfinite(fr.frontend_ms) else 0.0) + b_ms))
            if progress is not None:
                wall = time.perf_counter() - start
                progress(fr, (fr.t_ns - self.t_first) * 1e-9 / wall if wall > 0 else float("nan"))
        self._close_segment()
        counts["posed"] = len(self.frames)
        counts["uninitialized"] = counts["processed"] - counts["posed"] - counts["lost"] - counts["no_imu"]
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
        data_s = (t_last - self.t_first) * 1e-9 if t_last is not None else 0.0
        return RunResult(self.frames, self.segments, self.events, timing, counts, stopped, wall, data_s, self.params, cpu)

    # ----------------------------------------------------------------------------------------------
    def _step(self, fr: FrameInput) -> StepOutcome:
        """One frame; returns its status for the counts: posed, uninitialized, lost, no_imu."""
        t = fr.t_ns
        if not (self.imu.t[0] <= t <= self.imu.t[-1]) or any(a < t < b for a, b in self._gaps):
            return StepOutcome.NO_IMU
        if self.loop.smoother is None:
            return self._initialize(fr)
        _, t_kf = self._live()
        gap = next(((a, b) for a, b in self._gaps if t_kf <= a < t), None)
        if gap is not None:
            self.event(t, "imu_gap", f"IMU gap of {(gap[1] - gap[0]) * 1e-9:.3f} s since the last keyframe: "
                       "re-initializing")
            self._lose(t, propagate=False)
            return self._initialize(fr)
        usable = len(fr.ids) >= self.cfg.tracking.min_features and not ("black" in fr.flags or "frozen" in fr.flags)
        if usable and (fr.keyframe or self.lost_since is not None):
            if self.lost_since is not None:
                self.event(t, "tracking_recovered", f"after {(t - self.lost_since) * 1e-9:.3f} s of IMU-only propagation")
                self.lost_since = None
            self._add_keyframe(fr)
            return StepOutcome.POSED
        if not usable and self.lost_since is None:
            self.lost_since = t
            why = ", ".join(fl for fl in fr.flags if fl in ("black", "frozen")) or f"{len(fr.ids)} features"
            self.event(t, "tracking_lost", f"{why} (< {self.cfg.tracking.min_features}): IMU-only propagation")
        if self.lost_since is not None and (t - t_kf) * 1e-9 > self.cfg.tracking.max_imu_only_s:
            self.event(t, "reinit_needed", f"no vision for {(t - t_kf) * 1e-9:.3f} s "
                       f"(> max_imu_only_s = {self.cfg.tracking.max_imu_only_s} s): re-initializing")
            self._lose(t, propagate=True)
            return self._initialize(fr) if usable else StepOutcome.LOST
        try:  # refined against the window while tracking, else IMU-propagated (emitted by _on_estimate)
            self.loop.frame(t, fr.ids, fr.xn, refine=self.lost_since is None and usable)
        except ValueError as e:  # bad input (e.g. a degenerate IMU noise model), as for a keyframe
            raise PipelineStop(f"back-end failed at t = {t} ns: {e}") from None
        return StepOutcome.POSED

    def _live(self) -> tuple[Segment, int]:
        """The current segment and the last keyframe stamp (after an initialization)."""
        if self.loop.smoother is None or self.segment is None:
            raise PipelineStop("internal: no initialized segment")
        return self.segment, self.loop.t_kf

    def _on_estimate(self, e: OnlineEstimate) -> None:
        """The keyframe loop's online estimate of a frame, as a FrameEstimate of the current segment."""
        seg, _ = self._live()
        if e.keyframe:
            seg.keyframe_t_ns.append(e.t_ns)
            seg.causal.append(e.x)
        status = FrameStatus.IMU_ONLY if self.lost_since is not None and not e.keyframe else FrameStatus.TRACKING
        estimate = FrameEstimate(e.t_ns, status, e.keyframe, len(self.segments), len(seg.causal) - 1, e.x, e.covariance)
        self.frames.append(estimate)
        if self.on_estimate is not None:
            self.on_estimate(estimate)

    def _add_keyframe(self, fr: FrameInput) -> None:
        seg, _ = self._live()
        try:
            up = self.loop.add_keyframe(fr.t_ns, fr.ids, fr.xn)
        except (ValueError, RuntimeError) as e:
            raise PipelineStop(f"back-end failed at t = {fr.t_ns} ns: {e}") from None
        if up.reset:
            seg.resets += 1

    # ----------------------------------------------------------------------------------------------
    def _lose(self, t: int, propagate: bool) -> None:
        """Closes the segment; the last estimate (propagated to t when possible) becomes the gauge reference."""
        self._live()
        ref, self.reference_t = self.loop.latest, self.loop.t_kf
        if propagate:
            ref, self.reference_t = self.loop.propagate(t), t
        self._close_segment()
        self.reference = ref
        self.lost_since = None

    def _close_segment(self) -> None:
        if self.loop.smoother is None:
            return
        seg, _ = self._live()
        seg.resets = max(seg.resets, self.loop.num_resets())
        hist, _ = self.loop.close()
        if len(hist) == len(seg.causal) + 1:  # the run stopped inside an update (its keyframe is not posed)
            hist = hist[:-1]
        seg.smoothed = hist
        if len(hist) != len(seg.causal):
            raise PipelineStop(f"internal: smoother history has {len(hist)} keyframes, expected {len(seg.causal)}")
        self.segments.append(seg)
        self.segment, self.buffer = None, []

    def _initialize(self, fr: FrameInput) -> StepOutcome:
        """Tries to initialize at this frame (standstill) or over the buffered frames (in motion)."""
        ini = self.cfg.init
        if len(fr.ids) < self.cfg.tracking.min_features:
            self.buffer = []
            return StepOutcome.UNINITIALIZED
        re = "re-" if self.reference is not None else ""
        sel = slice(int(np.searchsorted(self.imu.t, fr.t_ns)), None)  # the samples from the frame on (views)
        try:
            t_end = detect_standstill(self.imu.t[sel], self.imu.acc[sel], self.imu.gyro[sel],
                                      window_s=ini.standstill_window_s, gyro_dev_max=ini.standstill_gyro_dev,
                                      acc_dev_max=ini.standstill_acc_dev)
        except ValueError:
            t_end = None
        if t_end is not None and (t_end - fr.t_ns) * 1e-9 >= ini.standstill_window_s:
            carried = self._carried(fr.t_ns)
            pos = carried.state.p if carried is not None else np.zeros(3)
            sig_yaw = ini.sigma_yaw if not re else self.cfg.tracking.reinit_sigma_rot
            sig_pos = ini.sigma_pos if carried is None else carried.sigma_pos
            r = standstill_init(self.imu.t[sel], self.imu.acc[sel], self.imu.gyro[sel], t_end, self.params.gravity, pos,
                                sigma_yaw=sig_yaw, sigma_pos=sig_pos, sigma_vel=ini.sigma_vel,
                                sigma_acc_bias=ini.sigma_acc_bias)
            x0 = r.state
            if carried is not None:
                A = yaw_alignment(carried.state.R, x0.R)
                x0 = KeyframeState(A @ x0.R, x0.p, x0.v, x0.bias_acc, x0.bias_gyro)
                self.event(fr.t_ns, "reinit_reference", carried.message)
            self._start(fr, x0, r.covariance, f"{re}standstill",
                        f"still for {(t_end - fr.t_ns) * 1e-9:.2f} s ({r.samples} IMU samples), "
                        f"b_g = {np.round(x0.bias_gyro, 5).tolist()}")
            return StepOutcome.POSED
        if not ini.in_motion:
            self.buffer = []
            return StepOutcome.UNINITIALIZED
        self.buffer.append(fr)
        if len(self.buffer) < ini.in_motion_min_frames:
            return StepOutcome.UNINITIALIZED
        res = initialize_in_motion(self.imu_data, _tracks_of(self.buffer), self.calibration,
                                   min_frames=ini.in_motion_min_frames, max_frames=ini.in_motion_max_frames,
                                   imu_params=self.params)
        if res.status != InitStatus.UNIQUE or res.state is None or res.bias_acc is None or res.bias_gyro is None:
            if len(self.buffer) >= ini.in_motion_max_frames:
                self.buffer.pop(0)
            return StepOutcome.UNINITIALIZED
        first, rest = self.buffer[0], self.buffer[1:]
        sig_yaw, sig_pos = ini.sigma_yaw, ini.sigma_pos
        carried = self._carried(first.t_ns)
        if carried is not None:
            sig_yaw, sig_pos = self.cfg.tracking.reinit_sigma_rot, carried.sigma_pos
        try:  # the visual-inertial MAP over the window; the smoother starts from it with the same prior
            ref = refine_window(self.imu_data, _tracks_of(self.buffer), self.calibration, res, self.params,
                                sigma_tilt=ini.sigma_tilt_in_motion, sigma_vel=ini.sigma_vel_in_motion,
                                sigma_acc_bias=ini.sigma_acc_bias, sigma_gyro_bias=ini.sigma_gyro_bias,
                                sigma_yaw=sig_yaw, sigma_pos=sig_pos, pixel_sigma=self.cfg.backend.pixel_sigma)
        except RuntimeError:  # singular window information (marginalCovariance): wait for more frames
            if len(self.buffer) >= ini.in_motion_max_frames:
                self.buffer.pop(0)
            return StepOutcome.UNINITIALIZED
        x0, P0 = ref.states[0], ref.prior_covariance
        if carried is not None:  # yaw and position of the reference; v <- v + dv is in world axes
            A = yaw_alignment(carried.state.R, np.asarray(x0.R))
            x0 = KeyframeState(A @ x0.R, A @ x0.p + carried.state.p, A @ x0.v, x0.bias_acc, x0.bias_gyro)
            T = np.eye(15)
            T[6:9, 6:9] = A
            P0 = T @ P0 @ T.T
            self.event(first.t_ns, "reinit_reference", carried.message)
        self._start(first, x0, P0, f"{re}in-motion", res.reason, span_s=ini.in_motion_span_s)
        for f in rest:  # replay the window's frames through the smoother (their information enters once)
            self._step(f)
        return StepOutcome.POSED

    def _carried(self, t: int) -> CarriedReference | None:
        """The reference carried to t for a re-initialization starting there (None for a first start)."""
        if self.reference is None:
            return None
        return carry_reference(self.reference, self.reference_t, t, self.imu, self.params, self._gaps,
                               self.cfg.tracking.reinit_sigma_pos)

    def _start(self, fr: FrameInput, x0: KeyframeState, P0: np.ndarray, method: str, detail: str,
               span_s: float = 0.0) -> None:
        self.segment = Segment(fr.t_ns, method)
        self.buffer = []
        self.reference = None
        self.lost_since = None
        self.loop.start(fr.t_ns, x0, P0, fr.ids, fr.xn, span_s, at_rest=method.endswith("standstill"),
                        monitor=ConsistencyMonitor(self.cfg.backend.window))
        self.event(fr.t_ns, "initialized", f"{method}: {detail}")


def _tracks_of(frames: list[FrameInput]) -> Tracks:
    """The buffered frames as previo.datasets.Tracks (for the in-motion initializer)."""
    order = [np.argsort(f.ids, kind="stable") for f in frames]
    frame = np.concatenate([np.full(len(f.ids), i, np.int64) for i, f in enumerate(frames)])
    ids = np.concatenate([f.ids[o] for f, o in zip(frames, order)])
    xn = np.concatenate([f.xn[o] for f, o in zip(frames, order)]).reshape(-1, 2)
    return Tracks(np.array([f.t_ns for f in frames], np.int64), frame, ids, xn)


def smoothed_states(result: RunResult, imu: ImuStream, params) -> list[KeyframeState]:
    """Per posed frame: its keyframe's final fixed-lag estimate, IMU-propagated to the frame time."""
    out = []
    for f in result.frames:
        seg = result.segments[f.segment]
        x = seg.smoothed[f.anchor]
        t_kf = seg.keyframe_t_ns[f.anchor]
        if f.t_ns == t_kf:
            out.append(x)
            continue
        out.append(imu.propagate(params, x, t_kf, f.t_ns))
    return out
