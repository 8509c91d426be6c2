"""The cluster configuration files: valid against the schemas of the libraries that read them."""

from __future__ import annotations

import importlib.util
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


def operator_schema(kind: str) -> dict[str, Any]:
    """The openAPIV3Schema of the Dask Kubernetes operator's custom resource ``kind``,
    from the CRD its Helm chart installs (in the dask-kubernetes package; not imported),
    strict as the API server is: a field it does not describe would be dropped."""
    spec = importlib.util.find_spec("dask_kubernetes")
    assert spec is not None and spec.submodule_search_locations, "dask-kubernetes is needed"
    crds = Path(spec.submodule_search_locations[0]) / "operator/deployment/helm"
    crd = yaml.safe_load((crds / f"dask-kubernetes-operator/crds/{kind.lower()}.yaml").read_text())
    assert crd["spec"]["names"]["kind"] == kind
    (version,) = (v for v in crd["spec"]["versions"] if v["served"])
    return strict(version["schema"]["openAPIV3Schema"])


def strict(schema: Any) -> Any:
    """``schema`` with ``additionalProperties: false`` on every object that lists its
    properties and does not preserve unknown fields (structural schemas prune them)."""
    if isinstance(schema, list):
        return [strict(s) for s in schema]
    if not isinstance(schema, dict):
        return schema
    out = {k: strict(v) for k, v in schema.items()}
    if "properties" in out and not schema.get("x-kubernetes-preserve-unknown-fields"):
        out.setdefault("additionalProperties", False)
    return out


def test_kubernetes_cluster_follows_the_operators_crd() -> None:
    documents = list(yaml.safe_load_all((CLUSTER / "kubernetes" / "daskcluster.yaml").read_text()))
    (resource,) = documents  # the DaskCluster alone: results come back through the sweep
    assert resource["apiVersion"] == "kubernetes.dask.org/v1"
    assert resource["kind"] == "DaskCluster"
    schema = operator_schema("DaskCluster")
    jsonschema.validate({"spec": resource["spec"]}, schema)
    spec = resource["spec"]
    worker = spec["worker"]["spec"]["containers"][0]
    assert "dask-worker" in " ".join(worker["args"]) and "--nthreads" in worker["args"]
    assert "volumes" not in spec["worker"]["spec"]  # no shared folder: run files shipped back
    scheduler = spec["scheduler"]["spec"]["containers"][0]
    assert {p["containerPort"] for p in scheduler["ports"]} == {8786, 8787}


def test_the_crd_check_catches_a_misplaced_field() -> None:
    documents = list(yaml.safe_load_all((CLUSTER / "kubernetes" / "daskcluster.yaml").read_text()))
    spec = documents[0]["spec"]
    spec["worker"]["replica"] = spec["worker"].pop("replicas")  # a typo the server would drop
    with pytest.raises(jsonschema.ValidationError, match="replica"):
        jsonschema.validate({"spec": spec}, operator_schema("DaskCluster"))
