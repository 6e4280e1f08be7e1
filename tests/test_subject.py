"""Subject YAML: round trip, Table 3.2, and one test per kind of bad input."""

import os

import pytest
import yaml

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.model.subject import THESIS_SUBJECTS, Subject, load_subject, save_subject


def write_yaml(path, d):
    with open(path, "w") as f:
        yaml.safe_dump(d, f, sort_keys=False)
    return str(path)


GOOD = {"name": "S1", "sex": "F", "age": 30, "height": 1.55, "mass": 46.0, "model": "thesis"}


def test_thesis_subjects_are_table_3_2():
    assert list(THESIS_SUBJECTS) == [f"S{i}" for i in range(1, 8)]
    table = {  # Table 3.2: sex, age, height m, mass kg
        "S1": ("F", 30, 1.55, 46), "S2": ("M", 30, 1.83, 77), "S3": ("M", 27, 1.75, 76),
        "S4": ("M", 24, 1.80, 102), "S5": ("M", 25, 1.85, 74), "S6": ("F", 24, 1.75, 65),
        "S7": ("M", 23, 1.75, 75)}
    for name, (sex, age, h, m) in table.items():
        s = THESIS_SUBJECTS[name]
        assert (s.sex, s.age, s.height, s.mass) == (sex, age, h, m)
    # Mean body mass of the cohort, by hand: 515 / 7 kg.
    assert sum(s.mass for s in THESIS_SUBJECTS.values()) / 7 == pytest.approx(73.571, abs=1e-3)


def test_round_trip_with_name_model(tmp_path):
    s = load_subject(write_yaml(tmp_path / "S1.yaml", GOOD))
    assert s == Subject("S1", "F", 1.55, 46.0, age=30.0, model="thesis")
    save_subject(s, tmp_path / "copy.yaml")
    assert load_subject(tmp_path / "copy.yaml") == s


def test_round_trip_exact_floats_and_no_optional(tmp_path):
    s = Subject("X", "M", 1.7834567890123457, 81.30000000000001)
    save_subject(s, tmp_path / "x.yaml")
    back = load_subject(tmp_path / "x.yaml")
    assert back == s and back.age is None and back.model is None


def test_model_path_resolved_relative_to_subject_file(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "subjects").mkdir()
    model = tmp_path / "models" / "S1_model.yaml"
    model.write_text("base: thesis\n")
    path = write_yaml(tmp_path / "subjects" / "S1.yaml", {**GOOD, "model": "../models/S1_model.yaml"})
    s = load_subject(path)
    assert os.path.isabs(s.model) and s.model == str(model)
    # Saved elsewhere, the path is rewritten relative to the new folder and reads back the same.
    (tmp_path / "elsewhere").mkdir()
    save_subject(s, tmp_path / "elsewhere" / "S1.yaml")
    text = (tmp_path / "elsewhere" / "S1.yaml").read_text()
    assert "../models/S1_model.yaml" in text
    assert load_subject(tmp_path / "elsewhere" / "S1.yaml") == s


def test_model_file_in_same_folder_keeps_being_a_path(tmp_path):
    (tmp_path / "m.yaml").write_text("base: thesis\n")
    s = load_subject(write_yaml(tmp_path / "S.yaml", {**GOOD, "model": "m.yaml"}))
    save_subject(s, tmp_path / "S2.yaml")
    assert "./m.yaml" in (tmp_path / "S2.yaml").read_text()
    assert load_subject(tmp_path / "S2.yaml").model == str(tmp_path / "m.yaml")


def test_missing_model_file(tmp_path):
    path = write_yaml(tmp_path / "S1.yaml", {**GOOD, "model": "nowhere/model.yaml"})
    with pytest.raises(DataError, match="no such file") as e:
        load_subject(path)
    assert path in str(e.value) and "'model'" in str(e.value)


def test_unknown_key_names_file_key_and_nearest(tmp_path):
    d = dict(GOOD)
    d["hieght"] = d.pop("height")
    path = write_yaml(tmp_path / "S1.yaml", d)
    with pytest.raises(DataError) as e:
        load_subject(path)
    msg = str(e.value)
    assert path in msg and "'hieght'" in msg and "did you mean 'height'" in msg


def test_missing_required_key_named(tmp_path):
    d = {k: v for k, v in GOOD.items() if k != "mass"}
    path = write_yaml(tmp_path / "S1.yaml", d)
    with pytest.raises(DataError, match="required key 'mass' is missing") as e:
        load_subject(path)
    assert path in str(e.value)


@pytest.mark.parametrize("key,value,fragment", [
    ("sex", "female", "'sex' must be 'F' or 'M'"),
    ("height", 175, "give the height in metres"),
    ("height", 0.5, "outside (0.5, 2.5) m"),
    ("mass", 300.0, "outside (10.0, 300.0) kg"),
    ("age", -1, "'age' = -1.0 years must be >= 0"),
    ("height", True, "'height' must be a finite number"),
    ("mass", "70kg", "'mass' must be a finite number"),
])
def test_bad_values(tmp_path, key, value, fragment):
    path = write_yaml(tmp_path / "S1.yaml", {**GOOD, key: value})
    with pytest.raises(DataError) as e:
        load_subject(path)
    assert fragment in str(e.value) and path in str(e.value)


def test_not_a_mapping_and_bad_yaml(tmp_path):
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(DataError, match="expected a mapping"):
        load_subject(p)
    p = tmp_path / "broken.yaml"
    p.write_text("name: [S1\n")
    with pytest.raises(DataError, match="not valid YAML"):
        load_subject(p)


def test_direct_construction_is_validated():
    with pytest.raises(DataError, match="outside"):
        Subject("S", "M", 1.8, 5.0)
