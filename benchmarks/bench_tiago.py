"""FIGAROH's frozen TIAGo protocol: each model on the training and validation files.

    python benchmarks/bench_tiago.py

Fits on the training file only (37 postures, 2021-11-30), predicts the validation file
(62 postures, 2021-11-26); the confirmation set in ``reserved/`` is never read. Prints the
norm RMSE (mm) of each model beside FIGAROH's published numbers, and per posture group as
FIGAROH reports them: repeated (every joint within 0.01 of a training posture), new
(inside the training joint ranges ± 0.05), out of range. ``complete+compliance`` is
the complete model with the compliances of the joints the arm's own weight loads;
``auto`` is the model each rule chooses on the training rows (the staged one rule of
every arm, the default; AICc, the serial arms' former default; 5-fold CV and the one-SE
rule; GCV).
"""

from __future__ import annotations

import sys

import numpy as np

from study import load_robot
from study.calibration import CalibrationSettings, calibrate_model, model_for, model_inputs
from study.measurements import POSTURE_GROUPS, posture_groups, read_measurements
from study.models import serial_candidates
from study.resources import data_dir

TRAINING = "figaroh_tiago_mocap_training_2021-11-30.csv"
VALIDATION = "figaroh_tiago_mocap_validation_2021-11-26.csv"
#: FIGAROH's published norm RMSE, mm: training, validation.
FIGAROH = {"registration": (3.37, 4.87), "offsets": (2.88, 4.23), "complete": (1.64, 3.07)}
LM = CalibrationSettings(method="lm", loss="linear")
#: ``auto``'s rules: the default (the staged one rule), AICc, 5-fold CV's one-SE rule, GCV.
RULES = ("staged", "aicc", "one_se", "gcv")
FRAMES = ("unknown", "unknown")  # the measurement frame and the marker


def main() -> int:
    """Print the table; exit 0 (skipping, with a message, when the files are absent)."""
    folder = data_dir()
    if folder is None or not (folder / TRAINING).is_file():
        print(f"skipped: {TRAINING} not found (set $STUDY_SHARED_DATA to the shared data folder)")
        return 0
    robot = load_robot("tiago")

    def read(name):
        return read_measurements(
            folder / name, mapping="figaroh_tiago", robot=robot, frame="device"
        )

    training, validation = read(TRAINING), read(VALIDATION)
    groups = posture_groups(training.q, validation.q)
    labels = POSTURE_GROUPS
    counts = " / ".join(f"{label} {int(np.sum(groups == label))}" for label in labels)
    print(f"validation posture groups: {counts}")
    print(f"{'model':<44}{'n':>4}{'train':>8}{'valid':>8}   FIGAROH   " + "  ".join(labels))
    names = ("registration", "offsets", "dh", "complete", "complete+compliance")
    runs = [(name, None) for name in names] + [("auto", rule) for rule in RULES]
    for name, rule in runs:
        if name == "complete+compliance":  # study calibrate --model complete --compliance
            model, choice = serial_candidates(robot)[name](robot, training), None
        else:
            model, choice = model_for(robot, training, name, *FRAMES, repeats=3, rule=rule)
        result = calibrate_model(robot, training, LM, model)
        fitted = result.model  # a compliant model's clipped joints are in its result's
        errors = {
            label: np.linalg.norm(
                fitted.positions(model_inputs(fitted, d), result.x) - d.positions_m, axis=1
            )
            * 1e3
            for label, d in (("train", training), ("valid", validation))
        }
        rms = {k: float(np.sqrt(np.mean(v**2))) for k, v in errors.items()}
        by_group = [np.sqrt(np.mean(errors["valid"][groups == g] ** 2)) for g in labels]
        label = name if choice is None else f"auto ({choice['rule']}): {choice['chosen']}"
        peer = FIGAROH.get(name)
        peer_text = f"{peer[0]:.2f}/{peer[1]:.2f}" if peer else "   -     "
        print(
            f"{label:<44}{int(result.identified.sum()):>4}{rms['train']:>8.2f}{rms['valid']:>8.2f}"
            f"   {peer_text}   " + "  ".join(f"{v:.2f}" for v in by_group)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
