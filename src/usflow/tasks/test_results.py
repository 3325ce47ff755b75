"""Test values collected per test set and item, kept for tables and logged as means: shared by the tasks."""

from __future__ import annotations

from collections import defaultdict

import numpy as np


class CollectsTestResults:
    """LightningModule mixin: ``test_values(name)[metric]`` lists filled during testing become
    :attr:`test_results` (``{test set: {metric: per-item values}}``, with the items' ``sequence`` names for
    per-location statistics) at the end of the test epoch, and each metric's mean is logged as
    ``test/<test set>/<metric>``."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.test_results: dict[str, dict[str, list]] = {}
        self._test_values: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))

    def test_values(self, name: str) -> dict[str, list]:
        """The lists of test set ``name``, by metric, to extend with each item's values."""
        return self._test_values[name]

    def on_test_epoch_start(self) -> None:
        self._test_values.clear()

    def on_test_epoch_end(self) -> None:
        self.test_results = {name: dict(values) for name, values in self._test_values.items()}
        for name, values in self.test_results.items():
            for key, v in values.items():
                if key != "sequence":  # the items' location names (per-location statistics), not a metric
                    self.log(f"test/{name}/{key}", float(np.nanmean(v)), add_dataloader_idx=False)
