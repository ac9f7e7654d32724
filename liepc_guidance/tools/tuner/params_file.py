"""ROS 2 parameters files: reading the first node's parameters, writing a tuned file."""

from __future__ import annotations

from pathlib import Path

import yaml


class ParamsFileError(ValueError):
    """A parameters file cannot be read or is not a ROS 2 parameters file."""


def write_params_file(path: Path, params: dict, header: str,
                      template: Path | None = None) -> None:
    """Write a ROS 2 parameters file: ``template``'s parameters updated with ``params``."""
    base: dict = {}
    if template is not None and template.is_file():
        doc = yaml.safe_load(template.read_text(encoding="utf-8")) or {}
        base = dict(next(iter(doc.values()), {}).get("ros__parameters", {}))
    base.update(params)
    text = yaml.safe_dump({"/**": {"ros__parameters": base}}, sort_keys=False,
                          default_flow_style=None)
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    path.write_text(comment + text, encoding="utf-8")


def read_params_file(path: str) -> dict:
    """The ``ros__parameters`` of the first node entry of a ROS 2 parameters file."""
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ParamsFileError(f"cannot read parameters file {path!r}: {exc}") from None
    try:
        return dict(next(iter(doc.values()))["ros__parameters"])
    except (AttributeError, StopIteration, KeyError, TypeError, ValueError):
        raise ParamsFileError(f"{path!r} is not a ROS 2 parameters file "
                         "(<node>: ros__parameters: ...)") from None
