"""The ``demo:`` section of ``config/demo.yaml`` (bringup reads only its ``nodes:``)."""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from pathlib import Path
from typing import Any

import yaml

from kin_ros.paths import config_path

__all__ = ['DEFAULT_CONFIG', 'DemoSettings', 'load_settings']

DEFAULT_CONFIG = 'demo.yaml'


@dataclass(frozen=True)
class DemoSettings:
    """What the demo runs, records and asks; times in seconds, lengths in metres."""

    config: Path
    duration: float = 20.0
    output: Path = Path('runs/demo')
    source: str = 'robot1/camera'
    point: tuple[float, float, float] = (0.5, 0.0, 0.0)
    target: str = 'car1/base_link'
    world: str = 'world'
    robots: tuple[str, ...] = ('robot1', 'car1')
    record: tuple[str, ...] = ('/tf', '/tf_static')

    def with_overrides(self, **values: Any) -> DemoSettings:
        """Return a copy with the non-None ``values`` replaced (command-line options)."""
        return replace(self, **{k: v for k, v in values.items() if v is not None})

    def odom_topic(self, robot: str) -> str:
        """Return the odometry topic of a robot namespace (``/robot1/odom``)."""
        return f'/{robot}/odom'

    def base_frame(self, robot: str) -> str:
        """Return the body frame of a robot namespace (``robot1/base_link``)."""
        return f'{robot}/base_link'


def _resolve(config: str | Path | None) -> Path:
    if config is None:
        return config_path(DEFAULT_CONFIG)
    path = Path(config)
    if not path.exists() and not path.is_absolute():
        path = config_path(str(config))
    return path


def load_settings(config: str | Path | None = None) -> DemoSettings:
    """Read the ``demo:`` section of ``config`` (a path or a name in ``config/``).

    Raises ValueError naming the file and the field when something is missing or wrong.
    """
    path = _resolve(config).resolve()
    if not path.exists():
        raise ValueError(f'demo: no such config file {config!r} ({path})')
    data = yaml.safe_load(path.read_text()) or {}
    section = data.get('demo') or {}
    if not isinstance(section, dict):
        raise ValueError(f'{path}: "demo" must be a mapping')
    question = section.get('question') or {}
    defaults = DemoSettings(config=path)
    try:
        point = tuple(float(v) for v in question.get('point', defaults.point))
        settings = DemoSettings(
            config=path,
            duration=float(section.get('duration', defaults.duration)),
            output=Path(section.get('output', defaults.output)),
            source=str(question.get('source', defaults.source)),
            point=point,  # type: ignore[arg-type]
            target=str(question.get('target', defaults.target)),
            world=str(section.get('world', defaults.world)),
            robots=tuple(str(r) for r in section.get('robots', defaults.robots)),
            record=tuple(str(t) for t in section.get('record', defaults.record)))
    except (TypeError, ValueError) as err:
        raise ValueError(f'{path}: bad "demo" section: {err}') from None
    if len(settings.point) != 3 or not all(math.isfinite(v) for v in settings.point):
        raise ValueError(f'{path}: demo.question.point needs 3 finite numbers (m)')
    if not settings.duration > 0.0:
        raise ValueError(f'{path}: demo.duration must be > 0 s')
    return settings
