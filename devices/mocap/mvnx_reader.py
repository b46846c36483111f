"""Xsens MVNX (XML) reader: segment positions/orientations, Xsens' CoM and foot contacts.

Layout from the MVNX schema (``mvnx_schema_original.xsd`` as published with the
andres-fr/blender-mvnx-io project, and a sample file there): ``mvnx/subject`` with attribute
``frameRate``; ``subject/segments/segment`` (``label``, ``id``) give the segment order;
``subject/frames/frame`` (attributes ``time`` in ms, ``index``, ``type``; only ``type="normal"``
frames are motion — ``identity``/``tpose``/``tpose-isb`` are calibration poses) holds
whitespace-separated lists: ``orientation`` (4 per segment, q0 q1 q2 q3 = w x y z),
``position`` (3 per segment, metres, Z-up), optional ``centerOfMass`` (3) and
``footContacts`` (4 flags: LeftFoot_Heel, LeftFoot_Toe, RightFoot_Heel, RightFoot_Toe).
The XML namespace is ignored (matched by local name). Not tested on a file exported by MVN
(none with a known license was available): tested on a small file written to the schema.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from devices.mocap.trial import FloatArray, MocapFileError, MocapTrial


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def read_mvnx(path: str | Path) -> MocapTrial:
    """Read an MVNX file into a MocapTrial (segment origins in m, Z-up).

    Raises :class:`MocapFileError` (one line) when the file is not MVNX or lacks its frames."""
    try:
        return _read(path)
    except ET.ParseError as e:
        raise MocapFileError(f"{path}: not an MVNX file (XML: {e})") from None
    except (KeyError, ValueError, StopIteration) as e:
        what = f"no <{e.args[0]}> in a frame" if isinstance(e, KeyError) else str(e) or "empty"
        raise MocapFileError(f"{path}: not a usable MVNX file ({what})") from None


def _read(path: str | Path) -> MocapTrial:
    root = ET.parse(str(path)).getroot()
    subject = next((e for e in root.iter() if _local(e.tag) == "subject"), None)
    if subject is None:
        raise ValueError("no <subject>")
    rate = float(subject.get("frameRate", "60"))
    labels = [
        e.get("label", "") for e in subject.iter() if _local(e.tag) == "segment" and e.get("label")
    ]
    times, pos, quat, com, contacts = [], [], [], [], []
    for frame in subject.iter():
        if _local(frame.tag) != "frame" or frame.get("type", "normal") != "normal":
            continue
        fields = {_local(c.tag): c.text or "" for c in frame}
        times.append(float(frame.get("time", "0")) / 1000.0)
        pos.append(np.array(fields["position"].split(), dtype=float).reshape(-1, 3))
        quat.append(np.array(fields["orientation"].split(), dtype=float).reshape(-1, 4))
        if "centerOfMass" in fields:
            com.append(np.array(fields["centerOfMass"].split(), dtype=float)[:3])
        if "footContacts" in fields:
            contacts.append(np.array(fields["footContacts"].split(), dtype=float) > 0.5)
    if not pos:
        raise ValueError("no normal frames")
    p = np.stack(pos)
    q = np.stack(quat)
    points: dict[str, FloatArray] = {name: p[:, i] for i, name in enumerate(labels)}
    orientations = {name: q[:, i] for i, name in enumerate(labels)}
    t = np.asarray(times)
    return MocapTrial(
        time=t - t[0],
        points=points,
        rate=rate,
        source=str(path),
        com=np.stack(com) if len(com) == len(t) else None,
        orientations=orientations,
        foot_contacts=np.stack(contacts) if len(contacts) == len(t) else None,
    )
