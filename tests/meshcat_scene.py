"""Read back what a Meshcat server holds: the viewer tests' decoder (not a test module).

``static_html()`` is the page a browser would load, with every drawing command the server
would replay to it embedded as base64 msgpack; these helpers decode it so that tests/test_viewer.py
and tests/test_viewer_cluster.py check what is drawn and animated against closed forms. The
test modules in tests/ import it by name (pytest puts tests/ on ``sys.path``).
"""

from __future__ import annotations

import base64
import re
from typing import Any

import numpy as np
import umsgpack


def scene(handle: Any) -> list[dict[str, Any]]:
    """The drawing commands the handle's server would replay to a browser, decoded."""
    html = handle.meshcat.static_html()
    blobs = re.findall(r'base64,([A-Za-z0-9+/=]+)"', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def objects(cmds: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """{path: object} of every ``set_object`` command."""
    return {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}


def tracks(cmds: list[dict[str, Any]]) -> dict[str, Any]:
    """{path: {"fps": fps, track name: (times (K,), values (K, d))}} of the one animation."""
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1
    out: dict[str, Any] = {}
    for a in anims[0]["animations"]:
        clip = {"fps": a["clip"]["fps"]}
        for tr in a["clip"]["tracks"]:
            times = np.frombuffer(tr["times"].data, np.float32)
            values = np.frombuffer(tr["values"].data, np.float32).reshape(len(times), -1)
            clip[tr["name"].lstrip(".")] = (times, values)
        out[a["path"]] = clip
    return out
