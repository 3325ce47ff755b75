"""``usflow.registration.average_weights``: the uniform average of several networks of one registrar."""

import numpy as np
import pytest
import torch

from usflow.models.flownet import FlowNetRegistrar
from usflow.models.raft import RAFTRegistrar
from usflow.registration import average_weights, load_registrar, register
from tests.conftest import save_registrar


@pytest.fixture(scope="module")
def pair():
    """Two different 96 px images ``(96, 96)`` in [0, 1]."""
    rng = np.random.default_rng(3)
    return rng.random((96, 96), dtype=np.float32), rng.random((96, 96), dtype=np.float32)

def _raft_file(tmp_path, seed: int, num_iters: int = 1) -> str:
    torch.manual_seed(seed)
    return save_registrar(RAFTRegistrar(num_iters=num_iters), tmp_path / f"raft_seed{seed}_it{num_iters}.pt")


def test_the_average_holds_the_mean_of_every_parameter(tmp_path, pair):
    files = [_raft_file(tmp_path, seed) for seed in (0, 1, 2)]
    soup = load_registrar(average_weights(files, tmp_path / "soup.pt", name="soup"))
    nets = [load_registrar(f) for f in files]
    for name, value in soup.state_dict().items():
        mean = sum(net.state_dict()[name] for net in nets) / 3
        assert torch.allclose(value, mean, atol=1e-6), name
    assert not torch.equal(nets[0].state_dict()["raft.update_block.flow_head.conv2.weight"],
                           nets[1].state_dict()["raft.update_block.flow_head.conv2.weight"])  # the seeds differ
    ref, deformed = pair
    flow = register(ref, deformed, method="uraft", checkpoint=str(tmp_path / "soup.pt"))
    assert flow.shape == (*ref.shape, 2) and np.isfinite(flow).all()


def test_averaging_a_network_with_itself_gives_the_same_flows(tmp_path, pair):
    file = _raft_file(tmp_path, 0)
    soup = average_weights([file, file], tmp_path / "soup.pt")
    ref, deformed = pair
    assert np.array_equal(register(ref, deformed, method="uraft", checkpoint=str(soup)),
                          register(ref, deformed, method="uraft", checkpoint=file))


def test_files_that_cannot_be_averaged_are_refused_in_one_line(tmp_path):
    a, b = _raft_file(tmp_path, 0), _raft_file(tmp_path, 1)
    with pytest.raises(ValueError, match="at least two files"):
        average_weights([a], tmp_path / "soup.pt")
    with pytest.raises(ValueError, match="at least two files"):
        average_weights(a, tmp_path / "soup.pt")
    other_iterations = _raft_file(tmp_path, 2, num_iters=2)
    with pytest.raises(ValueError, match=r"raft_seed2_it2\.pt records .*num_iters.: 2"):
        average_weights([a, other_iterations], tmp_path / "soup.pt")
    narrow = save_registrar(FlowNetRegistrar(width=0.25), tmp_path / "narrow.pt")
    wide = tmp_path / "wide.pt"
    torch.save({**torch.load(save_registrar(FlowNetRegistrar(width=0.5), wide), weights_only=False),
                "registrar": torch.load(narrow, weights_only=False)["registrar"]}, wide)  # same record, other shapes
    with pytest.raises(ValueError, match="wide.pt's network has other parameters or shapes than"):
        average_weights([narrow, wide], tmp_path / "soup.pt")
    assert not (tmp_path / "soup.pt").exists()
    average_weights([a, b], tmp_path / "soup.pt")
    before = (tmp_path / "soup.pt").read_bytes()
    with pytest.raises(FileExistsError, match="soup.pt: exists"):
        average_weights([a, b], tmp_path / "soup.pt")
    assert (tmp_path / "soup.pt").read_bytes() == before
