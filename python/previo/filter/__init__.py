"""Filters: the EKF of Martinelli (IROS 2013) section VI (docs/martinelli.md)."""

from previo.filter.martinelli_ekf import (
                                          EkfRun,
                                          EkfState,
                                          MartinelliEkf,
                                          attitude_error_deg,
                                          global_frame_state,
                                          run_ekf,
)

__all__ = ["EkfRun", "EkfState", "MartinelliEkf", "attitude_error_deg", "global_frame_state", "run_ekf"]
