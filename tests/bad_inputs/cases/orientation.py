"""Hostile inputs of `robconf train-orientation` and `robconf predict-orientation`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("predict-raw-pickle", "predict-orientation {d}/good.h5 --model {d}/pickle.h5 -o {d}/o.h5", 3, "ModelError",
         names=["{d}/pickle.h5"], absent=["o.h5", "pwned"]),
    case("predict-model-pickle",
         "predict-orientation {d}/good.h5 --model {d}/model-pickle.h5 -o {d}/o.h5",
         3, "ModelError", names=["{d}/model-pickle.h5", "/orientation_model/pipeline"], absent=["o.h5", "pwned"]),
    case("predict-model-untrusted",
         "predict-orientation {d}/good.h5 --model {d}/model-untrusted.h5 -o {d}/o.h5",
         3, "ModelError", names=["{d}/model-untrusted.h5", "/orientation_model/pipeline"], absent=["o.h5"]),
    case("predict-model-deep",
         "predict-orientation {d}/good.h5 --model {d}/model-deep.h5 -o {d}/o.h5",
         3, "ModelError",
         names=["{d}/model-deep.h5", "/orientation_model" + "/x" * 33]),
    case("predict-log-as-model", "predict-orientation {d}/good.h5 --model {d}/good.h5 -o {d}/o.h5", 3, "ModelError",
         names=["{d}/good.h5", "/orientation_model"]),
    case("predict-model-missing", "predict-orientation {d}/good.h5 --model {d}/nope.h5 -o {d}/o.h5", 2, "UsageError",
         names=["{d}/nope.h5"]),
    case("train-not-hdf5", "train-orientation {d}/text.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/text.h5"], absent=["o.h5"]),
    case("train-unlabelled", "train-orientation {d}/good.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/good.h5", "/meta"], absent=["o.h5"]),
    case("train-out-dir", "train-orientation {d}/good.h5 -o {d}/a-folder", 2, "UsageError", names=["{d}/a-folder"]),
    case("train-evaluate-one-subject",
         "train-orientation {d}/grasp-one-subject.h5 --evaluate all -o {d}/o.h5",
         3, "DataError", names=["{d}/grasp-one-subject.h5"], absent=["o.h5"]),
    case("train-labels-all-unlabelled", "train-orientation {d}/grasp-unlabelled.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/grasp-unlabelled.h5"], absent=["o.h5"]),
    case("train-one-class", "train-orientation {d}/grasp-one-class.h5 --evaluate none -o {d}/o.h5", 3, "DataError",
         names=["{d}/grasp-one-class.h5"], absent=["o.h5"]),
    case("predict-model-schema-bomb",
         "predict-orientation {d}/good.h5 --model {d}/model-schema-bomb.h5 -o {d}/o.h5",
         3, "ModelError", names=["{d}/model-schema-bomb.h5", "/orientation_model/pipeline"], absent=["o.h5"]),
    case("predict-model-npy-bomb",
         "predict-orientation {d}/good.h5 --model {d}/model-npy-bomb.h5 -o {d}/o.h5",
         3, "ModelError", names=["{d}/model-npy-bomb.h5", "/orientation_model/pipeline"], absent=["o.h5"]),
]
