"""Entry point: `python import.py src=FILE out_dir=DIR [overrides]` (Hydra; configs/import.yaml). The logic is in
usflow.cli.importing (a DICOM image or cine loop, or a video, as a usflow dataset)."""

import os

import hydra
from omegaconf import DictConfig

from usflow.cli.entry import entry_point

os.environ.setdefault("USFLOW_ROOT", os.path.dirname(os.path.abspath(__file__)))


@hydra.main(version_base="1.3", config_path="configs", config_name="import")
@entry_point
def main(cfg: DictConfig):
    from usflow.cli.importing import import_file

    return import_file(cfg)


if __name__ == "__main__":
    main()
