"""Data order and item randomness that are functions of (training seed, epoch, position), so that a run
interrupted mid-epoch resumes on exactly the batches, crops and augmentations it would have seen.

Every random choice an item makes (a crop, a swap, an elastic field) draws from torch's generator. Here each
item is loaded under a generator seeded from (seed, epoch, position in the epoch) and the global generator is
restored afterwards, so loading data never consumes the model's random stream, the items do not depend on the
number of workers, and the loader's state is two integers that Lightning checkpoints with the run
(``state_dict`` / ``load_state_dict``: the epoch and the batches of it already consumed).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

__all__ = ["SeededOrder", "SeededItems", "ResumableDataLoader"]


class SeededOrder(Sampler):
    """The items ``0 … n-1`` of one epoch (a permutation seeded by (seed, epoch) when ``shuffle``), each with the
    seed its item is loaded under: yields ``(index, item_seed)``. ``skip``: positions of the current epoch already
    consumed (a resumed run), reset when the epoch changes.

    ``shard`` (training): under ``torch.distributed`` each process takes every ``world_size``-th position from
    its rank on (the order padded by its first items to a multiple of ``world_size``, as ``DistributedSampler``
    does), so the trainer must not add a sampler of its own (``use_distributed_sampler: false``). Without it every
    process sees every item (validation and test: each process computes the whole table).
    """

    def __init__(self, n: int, *, shuffle: bool, seed: int, shard: bool = False):
        self.n, self.shuffle, self.seed, self.shard = n, shuffle, int(seed), shard
        self.epoch = 0
        self.skip = 0

    def set_epoch(self, epoch: int) -> None:
        """Called by Lightning at the start of each epoch."""
        if epoch != self.epoch:
            self.epoch, self.skip = epoch, 0

    def __len__(self) -> int:
        return -(-self.n // self._world()[1])

    def __iter__(self) -> Iterator[tuple[int, int]]:
        if self.n == 0:
            return
        rank, world = self._world()
        order = (torch.randperm(self.n, generator=torch.Generator().manual_seed(self._seed(self.epoch)))
                 if self.shuffle else torch.arange(self.n))
        order = order.repeat(-(-len(self) * world // self.n))[: len(self) * world]
        for position in range(rank + self.skip * world, len(order), world):
            yield int(order[position]), self._seed(self.epoch, position)

    def _world(self) -> tuple[int, int]:
        return _world() if self.shard else (0, 1)

    def _seed(self, *key: int) -> int:
        return int(np.random.SeedSequence([self.seed, *key]).generate_state(1, dtype=np.uint64)[0] >> 1)


def _world() -> tuple[int, int]:
    """This process's rank and the number of processes (0, 1 outside ``torch.distributed``)."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        return torch.distributed.get_rank(), torch.distributed.get_world_size()
    return 0, 1


class SeededItems(Dataset):
    """``dataset`` indexed by ``(index, item_seed)``: the item is loaded with torch's generator seeded by
    ``item_seed``, and the caller's generator state is left as it was."""

    def __init__(self, dataset: Dataset):
        self.dataset = dataset

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, key: tuple[int, int]):
        index, item_seed = key
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(item_seed)
            return self.dataset[index]


class ResumableDataLoader(DataLoader):
    """A :class:`~torch.utils.data.DataLoader` over ``dataset`` in :class:`SeededOrder`, whose position in the
    epoch is saved and restored with a Lightning checkpoint.

    ``seed``: the training seed (default: torch's initial seed, which ``seed_everything`` set). ``shuffle``: a new
    seeded order every epoch, and under ``torch.distributed`` one share of it per process (:class:`SeededOrder`'s
    ``shard``). Other keyword arguments go to ``DataLoader`` (``batch_size``, ``num_workers``, ...), not ``sampler``.
    """

    def __init__(self, dataset: Dataset, *, shuffle: bool = False, seed: int | None = None, **kwargs):
        order = SeededOrder(len(dataset), shuffle=shuffle, seed=torch.initial_seed() if seed is None else seed,
                            shard=shuffle)
        # its own generator: creating an iterator draws a worker base seed, which would consume the global one
        super().__init__(SeededItems(dataset), sampler=order, generator=torch.Generator().manual_seed(order.seed), **kwargs)
        self.order = order
        self._consumed = 0  # batches of the current epoch handed out, skipped ones included

    def __iter__(self):
        batch_size = self.batch_size or 1
        self._consumed = -(-self.order.skip // batch_size)
        for batch in super().__iter__():
            self._consumed += 1
            yield batch

    def state_dict(self) -> dict[str, int]:
        return {"epoch": self.order.epoch, "batches": self._consumed}

    def load_state_dict(self, state: dict[str, int]) -> None:
        self.order.epoch = int(state["epoch"])
        self.order.skip = int(state["batches"]) * (self.batch_size or 1)
