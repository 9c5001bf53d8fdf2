"""The VIO pipeline (docs/pipeline.md): dataset -> front-end or tracks -> keyframes with preintegrated IMU
-> initialization -> fixed-lag smoother -> camera-rate and keyframe trajectories -> run directory."""

from previo.pipeline.config import (
                                    BackendConfig,
                                    InitConfig,
                                    InputConfig,
                                    PipelineConfig,
                                    TrackingConfig,
                                    load_config,
)
from previo.pipeline.inputs import RunInput, open_dataset
from previo.pipeline.runner import Pipeline, RunResult, smoothed_states
from previo.pipeline.session import run_dataset
from previo.pipeline.sources import FrameInput, image_source, track_source

__all__ = ["BackendConfig", "FrameInput", "InitConfig", "InputConfig", "Pipeline", "PipelineConfig", "RunInput",
           "RunResult", "TrackingConfig", "image_source", "load_config", "open_dataset", "run_dataset",
           "smoothed_states", "track_source"]
