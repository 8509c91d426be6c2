"""The cluster configuration files: valid against the schemas of the libraries that read them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import dask_jobqueue
import distributed
import jsonschema
import pytest
import yaml

CLUSTER = Path(__file__).parents[2] / "cluster"


def unknown_keys(config: Any, schema: dict[str, Any], path: str = "") -> list[str]:
    """Keys of ``config`` that the schema does not describe (jsonschema lets them pass)."""
    if not isinstance(config, dict) or "properties" not in schema:
        return []
    out = []
    for key, value in config.items():
        if key not in schema["properties"]:
            out.append(f"{path}{key}")
        else:
            out += unknown_keys(value, schema["properties"][key], f"{path}{key}.")
    return out


def schema_of(package: Any, name: str) -> dict[str, Any]:
    return yaml.safe_load((Path(package.__file__).parent / name).read_text())


@pytest.mark.parametrize("name", ["dask.yaml", "tls/dask-tls.yaml"])
def test_dask_configs_follow_distributed_schema(name: str) -> None:
    config = yaml.safe_load((CLUSTER / name).read_text())
    schema = schema_of(distributed, "distributed-schema.yaml")
    jsonschema.Draft7Validator(schema).validate(config)
    assert unknown_keys(config, schema) == []


def test_a_typo_is_caught() -> None:
    schema = schema_of(distributed, "distributed-schema.yaml")
    assert unknown_keys({"distributed": {"scheduler": {"allowed-failure": 2}}}, schema) == [
        "distributed.scheduler.allowed-failure"
    ]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"distributed": {"scheduler": {"allowed-failures": "two"}}}, schema)


def test_jobqueue_config_has_the_keys_dask_jobqueue_reads() -> None:
    config = yaml.safe_load((CLUSTER / "slurm" / "jobqueue.yaml").read_text())
    defaults = yaml.safe_load((Path(dask_jobqueue.__file__).parent / "jobqueue.yaml").read_text())
    slurm, known = config["jobqueue"]["slurm"], defaults["jobqueue"]["slurm"]
    assert set(slurm) <= set(known), set(slurm) - set(known)
    assert slurm["cores"] == slurm["processes"]  # one thread per worker process


def test_kubernetes_cluster_resource() -> None:
    documents = list(yaml.safe_load_all((CLUSTER / "kubernetes" / "daskcluster.yaml").read_text()))
    resource = next(d for d in documents if d["kind"] == "DaskCluster")
    claim = next(d for d in documents if d["kind"] == "PersistentVolumeClaim")
    assert claim["spec"]["accessModes"] == ["ReadWriteMany"]  # every worker writes into it
    assert resource["apiVersion"] == "kubernetes.dask.org/v1"
    assert resource["kind"] == "DaskCluster"
    spec = resource["spec"]
    worker = spec["worker"]["spec"]["containers"][0]
    assert "dask-worker" in " ".join(worker["args"]) and "--nthreads" in worker["args"]
    mounts = {m["mountPath"] for m in worker["volumeMounts"]}
    assert "/results" in mounts  # workers write run files into the shared results folder
    claims = {v["persistentVolumeClaim"]["claimName"] for v in spec["worker"]["spec"]["volumes"]}
    assert claims == {claim["metadata"]["name"]}
    scheduler = spec["scheduler"]["spec"]["containers"][0]
    assert {p["containerPort"] for p in scheduler["ports"]} == {8786, 8787}
