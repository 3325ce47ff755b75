"""Rewrite a guided U-RAFT chain saved by usflow before pipelines existed as a :class:`usflow.pipeline.Pipeline`.

Until then, ``RAFTRegistrar`` itself took ``guide`` (a frozen network whose flow, smoothed by ``guide_sigma``,
started ``init_method``), ``init_method`` / ``init_options`` (a classical method refined by the network) and
``final_refinement`` (variational refinement steps of its output). Each such file is the same computation as
a pipeline, stage by stage:

    [guide's stages] → FlowSmoothing(guide_sigma) → DIS / Farneback(init_options) → RAFT → refinement steps …

and the networks' weights move from ``net.guide.….raft.*`` to their stage's ``net.stages.<k>.raft.*``. This is
how ``weights/uraft_dis_vr_chain.pt`` was made from the chain ``make uraft`` trained then::

    .venv/bin/python weights/convert_guided_chain.py OLD.pt NEW.pt --name uraft+dis+vr
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from usflow.baselines import DISRegistrar, FarnebackRegistrar, FlowSmoothing, VariationalRefinementRegistrar
from usflow.models.raft import RAFTRegistrar
from usflow.registration import registrar_record

INITIALISERS = {"dis": DISRegistrar, "farneback": FarnebackRegistrar}
RAFT_TARGET = "usflow.models.raft.RAFTRegistrar"


def chain_stages(kwargs: dict, prefix: str = "net.") -> list[tuple[dict, str | None]]:
    """The stages of an old-format RAFT record's ``kwargs``, in order: ``(record, weights prefix or None)``."""
    if kwargs.get("output_sigma", 0.0):
        raise ValueError(f"output_sigma={kwargs['output_sigma']}: smoothing inside every iteration has no pipeline equivalent")
    stages = []
    if kwargs.get("guide") is not None:
        stages += chain_stages(kwargs["guide"], prefix + "guide.")
        stages.append((registrar_record(FlowSmoothing(sigma=kwargs.get("guide_sigma", 8.0))), None))
    if kwargs.get("init_method"):
        stages.append((registrar_record(INITIALISERS[kwargs["init_method"]](**(kwargs.get("init_options") or {}))), None))
    network = RAFTRegistrar(variant=kwargs["variant"], num_iters=kwargs["num_iters"], min_size=kwargs["min_size"])
    stages.append((registrar_record(network), prefix + "raft."))
    stages += [(registrar_record(VariationalRefinementRegistrar(**step)), None) for step in kwargs.get("final_refinement") or []]
    return stages


def convert(old_path: str | Path, new_path: str | Path, name: str) -> Path:
    """Write ``old_path``'s chain as a pipeline weights file ``new_path`` named ``name`` (never overwrites)."""
    new_path = Path(new_path)
    if new_path.exists():
        raise FileExistsError(f"new_path={new_path}: exists; choose a new file name")
    old = torch.load(old_path, map_location="cpu", weights_only=False)
    record = old.get("registrar", {})
    if record.get("target") != RAFT_TARGET or "guide" not in record.get("kwargs", {}):
        raise ValueError(f"{old_path}: expected an old-format U-RAFT record (RAFTRegistrar with a guide), got {record.get('target')}")
    stages = chain_stages(record["kwargs"])
    state = {}
    for k, (_, prefix) in enumerate(stages):
        if prefix is not None:
            state.update({f"net.stages.{k}.raft.{key[len(prefix):]}": v for key, v in old["state_dict"].items()
                          if key.startswith(prefix)})
    if len(state) != sum(1 for key in old["state_dict"] if key.startswith("net.")):
        raise ValueError(f"{old_path}: some network weights belong to no stage")
    new = {
        "registrar": {"target": "usflow.pipeline.Pipeline", "kwargs": {"stages": [r for r, _ in stages]}},
        "state_dict": state,
        "hyper_parameters": {"name": name},
        **({"simulator_version": old["simulator_version"]} if "simulator_version" in old else {}),
    }
    torch.save(new, new_path)
    return new_path


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--name", required=True, help="the pipeline's name in tables (what runs, e.g. uraft+dis+vr)")
    args = parser.parse_args()
    print("written:", convert(args.old, args.new, args.name))
