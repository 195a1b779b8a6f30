"""Every configuration field is documented and says whether its value is the paper's or ours."""

import dataclasses

from replication.domain.env import EnvConfig
from replication.publish.configs import config_frame, field_docs


def test_every_env_field_is_documented_with_its_source():
    docs = field_docs(EnvConfig)
    assert set(docs) == {f.name for f in dataclasses.fields(EnvConfig)}
    frame = config_frame(EnvConfig())
    assert set(frame["source"]) <= {"paper", "interpretation"}
    paper = set(frame.index[frame["source"] == "paper"])
    assert paper == {"dt", "max_steps", "max_acceleration", "dh"}
    assert frame.loc["stop_threshold", "source"] == "interpretation"
    assert frame.loc["dt", "value"] == "0.1"
