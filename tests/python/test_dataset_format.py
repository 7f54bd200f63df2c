"""The dataset written by `semgeonav-hil datagen` loads the way visualnav-transformer's
training code reads it: a pickled dict of NumPy arrays and numbered JPEG frames.

Run by the test command with the binary in SEMGEONAV_HIL:
    SEMGEONAV_HIL=target/debug/semgeonav-hil python -m unittest discover -s tests/python
"""

import math
import os
import pickle
import subprocess
import tempfile
import unittest
from pathlib import Path

import numpy as np
from PIL import Image

HIL = os.environ.get("SEMGEONAV_HIL", "semgeonav-hil")


class DatasetFormat(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = Path(cls.tmp.name) / "ds"
        subprocess.run(
            [HIL, "datagen", "--out", str(cls.root), "--trajectories", "3", "--seed", "5", "--workers", "2"],
            check=True,
            timeout=300,
        )
        cls.trajs = sorted(p for p in cls.root.iterdir() if p.is_dir())

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_layout_and_data_config(self):
        self.assertEqual(len(self.trajs), 3)
        names = (self.root / "traj_names.txt").read_text().split()
        self.assertEqual(names, [p.name for p in self.trajs])
        cfg = (self.root / "data_config.yaml").read_text()
        self.assertIn("metric_waypoint_spacing: 0.1", cfg)

    def test_pickle_holds_numpy_arrays_of_the_right_shapes(self):
        for traj in self.trajs:
            with open(traj / "traj_data.pkl", "rb") as f:
                data = pickle.load(f)
            self.assertEqual(set(data), {"position", "yaw"})
            pos, yaw = data["position"], data["yaw"]
            self.assertIsInstance(pos, np.ndarray)
            self.assertIsInstance(yaw, np.ndarray)
            self.assertEqual(pos.dtype, np.float64)
            self.assertEqual(yaw.dtype, np.float64)
            t = len(list(traj.glob("*.jpg")))
            self.assertGreater(t, 10)
            self.assertEqual(pos.shape, (t, 2))
            self.assertEqual(yaw.shape, (t,))
            self.assertTrue(np.isfinite(pos).all() and np.isfinite(yaw).all())
            # Upstream's slicing and shape checks.
            self.assertEqual(pos[0:8:2].shape, (4, 2))
            self.assertEqual(len(yaw[0:8:2].shape), 1)
            # 4 Hz at <= 0.4 m/s: at most 0.1 m between frames; yaw within (-pi, pi].
            steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
            self.assertLessEqual(steps.max(), 0.1 + 1e-6)
            self.assertTrue((np.abs(yaw) <= math.pi + 1e-9).all())

    def test_frames_are_numbered_rgb_jpegs(self):
        traj = self.trajs[0]
        t = len(list(traj.glob("*.jpg")))
        for i in (0, t - 1):
            with Image.open(traj / f"{i}.jpg") as img:
                self.assertEqual(img.format, "JPEG")
                self.assertEqual(img.mode, "RGB")
                self.assertEqual(img.size, (160, 120))
        # Consecutive numbering from 0.
        self.assertEqual(sorted(int(p.stem) for p in traj.glob("*.jpg")), list(range(t)))


if __name__ == "__main__":
    unittest.main()
