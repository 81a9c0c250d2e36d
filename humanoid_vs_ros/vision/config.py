"""
Load ``config/vision.yaml`` (nodes ``feature_tracker`` and ``obstacle_detector``).

The file has ROS 2 layout (``<node>: ros__parameters: {group: {name: value}}``); each group maps
onto one frozen parameter dataclass, whose defaults mirror the file. Unknown names raise
``InvalidParameterError`` (a typo must not silently fall back to a default).
"""

from dataclasses import dataclass, fields
import os
from pathlib import Path
from typing import Optional

from humanoid_vs_ros.config import find_config
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.vision.eye_to_hand import DotPatternParams, FixedObstacleParams
from humanoid_vs_ros.vision.obstacle_depth import DepthObstacleParams
from humanoid_vs_ros.vision.obstacle_memory import MemoryParams
from humanoid_vs_ros.vision.tracker import TrackerParams
import yaml

GROUPS = {
    ('feature_tracker', 'tracker'): ('tracker', TrackerParams),
    ('feature_tracker', 'dot_pattern'): ('dot_pattern', DotPatternParams),
    ('obstacle_detector', 'depth'): ('depth', DepthObstacleParams),
    ('obstacle_detector', 'memory'): ('memory', MemoryParams),
    ('obstacle_detector', 'eye_to_hand'): ('eye_to_hand', FixedObstacleParams),
}


@dataclass(frozen=True)
class VisionConfig:
    """All vision parameters."""

    tracker: TrackerParams = TrackerParams()
    dot_pattern: DotPatternParams = DotPatternParams()
    depth: DepthObstacleParams = DepthObstacleParams()
    memory: MemoryParams = MemoryParams()
    eye_to_hand: FixedObstacleParams = FixedObstacleParams()


def default_config_path() -> Path:
    """``config/vision.yaml`` (:func:`humanoid_vs_ros.config.find_config`)."""
    return find_config('vision.yaml')


def build(cls, values: dict, where: str):
    """Instantiate the parameter dataclass ``cls`` from ``values`` (lists become tuples)."""
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise InvalidParameterError(f'{where}: unknown parameter(s) {unknown}')
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return cls(**kw)


def load_vision_config(path: Optional[os.PathLike] = None) -> VisionConfig:
    """Read the YAML file (default: ``default_config_path()``) into a ``VisionConfig``."""
    path = Path(path) if path is not None else default_config_path()
    with open(path, encoding='utf-8') as fh:
        doc = yaml.safe_load(fh) or {}
    out = {}
    for (node, group), (attr, cls) in GROUPS.items():
        params = (doc.get(node) or {}).get('ros__parameters') or {}
        values = params.get(group)
        if values is None:
            continue
        if not isinstance(values, dict):
            raise InvalidParameterError(f'{node}.{group} must be a mapping')
        out[attr] = build(cls, values, f'{path}: {node}.{group}')
    for node, body in doc.items():
        groups = ((body or {}).get('ros__parameters') or {})
        for group in groups:
            if (node, group) not in GROUPS:
                raise InvalidParameterError(f'{path}: unknown parameter group {node}.{group}')
    return VisionConfig(**out)
