#!/usr/bin/env python3
"""Writes tests/fixtures/python_session.mcap with the official Python `mcap` writer, in lure's schema
(topics, schema names, JSON fields), so the Rust reader is tested on a file it did not write.
Run: pip install mcap; python3 tests/interop/write_fixture.py
"""
import json
import math
import os

from mcap.writer import CompressionType, Writer

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.normpath(os.path.join(HERE, "..", "fixtures", "python_session.mcap"))
NS = 1_000_000_000


def main():
    with open(OUT, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="lure", library="python fixture writer")
        obj = json.dumps({"type": "object"}).encode()
        ids = {}
        for topic, schema in [
            ("/lure/session", "lure.SessionInfo"),
            ("/lure/robot_state", "lure.RobotState"),
            ("/lure/rod", "lure.Rod"),
            ("/lure/human", "lure.Human"),
            ("/lure/obstacles", "lure.Obstacles"),
            ("/lure/verbal", "lure.VerbalCommand"),
            ("/lure/markers", "lure.Marker"),
        ]:
            sid = w.register_schema(name=schema, encoding="jsonschema", data=obj)
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)

        def put(topic, t, msg):
            w.add_message(ids[topic], log_time=t, publish_time=t, data=json.dumps(msg).encode())

        put("/lure/session", 0, {
            "schema_version": 1, "source": "live", "subject": "py", "scenarios": ["come-here"],
            "robot_model": "go2", "joint_names": [f"j{i}" for i in range(12)], "software_version": "fixture",
            "notes": "written by tests/interop/write_fixture.py",
        })
        put("/lure/obstacles", 0, {"obstacles": [
            {"id": 0, "distractor": False, "shape": {"kind": "box", "position_m": [2.0, 0.0], "size_m": [0.3, 1.0, 0.2], "yaw_rad": 0.0}},
            {"id": 1, "distractor": True, "shape": {"kind": "cylinder", "position_m": [-1.0, 1.0], "radius_m": 0.2, "height_m": 0.3}},
        ]})
        put("/lure/markers", 0, {"kind": "scenario_start", "scenario": "come-here", "episode": 0})
        for k in range(50):  # 5 s at 10 Hz
            t = k * NS // 10
            x = 0.1 * k
            put("/lure/robot_state", t, {
                "position_m": [x, 0.0, 0.27], "orientation_xyzw": [0.0, 0.0, 0.0, 1.0],
                "linear_velocity_mps": [1.0, 0.0, 0.0], "angular_velocity_radps": [0.0, 0.0, 0.0],
                "joint_positions_rad": [0.0, 0.9, -1.8] * 4, "joint_velocities_radps": [0.0] * 12,
            })
            put("/lure/rod", t, {"tip_m": [x + 0.5, 0.0, 0.4], "goal_m": [x + 0.5, 0.0, 0.0], "tracked": True})
            put("/lure/human", t, {
                "left_shoulder_m": [4.0, 0.2, 1.4], "left_elbow_m": [4.0, 0.2, 1.1], "left_wrist_m": [4.0, 0.2, 0.85],
                "right_shoulder_m": [4.0, -0.2, 1.4], "right_elbow_m": [4.0, -0.2, 1.1],
                "right_wrist_m": [4.0, -0.2, 0.85], "pelvis_m": [4.0, 0.0, 0.9], "yaw_rad": math.pi, "tracked": True,
            })
        put("/lure/verbal", NS, {"text": "come here", "start_ns": NS // 2, "end_ns": NS, "source": "asr", "confidence": 0.9})
        put("/lure/verbal", 4 * NS, {"text": "Stop!", "start_ns": 4 * NS - NS // 4, "end_ns": 4 * NS, "source": "typed", "confidence": 1.0})
        w.finish()
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
