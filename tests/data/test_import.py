"""Importing real scanner data (``python import.py``): DICOM files from the installed pydicom-data package, a
video written here, force logs, the imaging region, privacy, and one clear line for every user mistake.

The DICOM files are pydicom's own test data (``pydicom.data.get_testdata_file(..., download=False)``); a missing
file is a failure (install the ``dev`` extra), never a skip, and nothing is downloaded.
"""

import json
import logging
from pathlib import Path

import cv2
import numpy as np
import pydicom
import pytest
from pydicom.data import get_testdata_file
from pydicom.pixels import apply_color_lut, get_decoder

from usflow.data.format import DatasetFormatError, read_dataset
from usflow.data.importing import import_scan, read_dicom

ROOT = Path(__file__).resolve().parents[2]
GENERATOR_KEYS = {"name", "source", "modality", "manufacturer", "transfer_syntax", "photometric_interpretation",
                  "n_frames", "pixel_spacing_source"}
# Tags that identify the patient, the study or the site; their values must never reach the written JSON files.
IDENTIFYING_TAGS = ("PatientName", "PatientID", "PatientBirthDate", "PatientSex", "PatientAge", "OtherPatientIDs",
                    "StudyDate", "SeriesDate", "AcquisitionDate", "ContentDate", "StudyTime", "SeriesTime",
                    "ContentTime", "AccessionNumber", "StudyID", "InstitutionName", "InstitutionAddress",
                    "ReferringPhysicianName", "PerformingPhysicianName", "OperatorsName", "StationName",
                    "StudyInstanceUID", "SeriesInstanceUID", "SOPInstanceUID", "DeviceSerialNumber")


def data_file(name: str) -> Path:
    path = get_testdata_file(name, download=False)
    assert path is not None, f"{name}: not installed; the tests need pydicom-data (pip install -e '.[dev]')"
    return Path(path)


def luma(rgb: np.ndarray) -> np.ndarray:
    """BT.601 luma of ``(..., 3)`` RGB in 0..255, as float (the importer's frames match it to ±1)."""
    return rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114


def sequence(root: Path):
    ds = read_dataset(root)
    (seq,) = ds.split("test")
    return ds, seq


def frames_of(seq) -> np.ndarray:
    return np.stack([np.rint(seq.load_image(i) * 255).astype(np.uint8) for i in range(len(seq))])


def one_line_error(excinfo, *fragments):
    message = str(excinfo.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """Each real file imported once with the defaults: name → dataset folder."""
    base = tmp_path_factory.mktemp("imported")
    names = ("OBXXXX1A_2frame.dcm", "OBXXXX1A_rle_2frame.dcm", "US1_UNCR.dcm", "gdcm-US-ALOKA-16.dcm")
    return {name: import_scan(data_file(name), base / Path(name).stem, progress=False) for name in names}


# ------------------------------------------------------------------------------------------- real DICOM files


def test_multiframe_palette_ultrasound(imported):
    """OBXXXX1A_2frame: 2 frames 600x800 PALETTE COLOR, spacing from its B-mode region (cm → mm), region mask."""
    source = pydicom.dcmread(data_file("OBXXXX1A_2frame.dcm"))
    bmode = source.SequenceOfUltrasoundRegions[0]
    assert bmode.RegionDataType == 1 and bmode.PhysicalUnitsXDirection == 3  # the file's own facts
    ds, seq = sequence(imported["OBXXXX1A_2frame.dcm"])
    assert ds.info.image_size == (600, 800) and ds.info.kind == "clip" and not ds.info.has_forces
    assert seq.name == "OBXXXX1A_2frame" and len(seq) == 2
    assert ds.info.pixel_spacing_mm == pytest.approx(10 * bmode.PhysicalDeltaX)  # 0.2623 mm
    generator = ds.info.generator
    assert generator["pixel_spacing_source"] == "ultrasound_region" and generator["n_frames"] == 2
    assert generator["photometric_interpretation"] == "PALETTE COLOR"
    assert generator["transfer_syntax"] == "Explicit VR Little Endian" and generator["modality"] == "US"
    expected = luma(apply_color_lut(source.pixel_array, source) / 256.0)  # 16-bit palette entries
    np.testing.assert_allclose(frames_of(seq), expected, atol=1.0)
    # no frame time in the file: the documented placeholder, 1 s per frame
    np.testing.assert_array_equal(seq.time_s, [0.0, 1.0])
    assert seq.attributes["frame_time_source"] == "unknown"
    # the region: inside the B-mode box (120, 60)-(799, 518), the sector in, burned-in text out
    region = seq.load_region()
    assert region.shape == (600, 800) and seq.has_region
    assert seq.attributes["region_bbox_xyxy"] == [120, 60, 799, 518]
    assert not region[:60].any() and not region[519:].any() and not region[:, :120].any()
    assert region[100:400:50, 460].all()  # down the middle of the sector
    assert not region[80:102, 125:300].any()  # "+ Cist Mag 1.06 cm", burned in inside the B-mode box
    assert 0.4 < region[60:519, 120:].mean() < 0.8


def test_rle_decodes_to_the_same_frames(imported):
    """OBXXXX1A_rle_2frame: RLE Lossless, the same 2 frames as the uncompressed file."""
    ds, seq = sequence(imported["OBXXXX1A_rle_2frame.dcm"])
    _, plain = sequence(imported["OBXXXX1A_2frame.dcm"])
    assert ds.info.generator["transfer_syntax"] == "RLE Lossless" and len(seq) == 2
    np.testing.assert_array_equal(frames_of(seq), frames_of(plain))
    np.testing.assert_array_equal(seq.load_region(), plain.load_region())


def test_rgb_ultrasound_without_regions(imported):
    """US1_UNCR: one 480x640 RGB frame, no ultrasound regions: spacing unknown, colour Doppler and text left out."""
    source = pydicom.dcmread(data_file("US1_UNCR.dcm"))
    assert "SequenceOfUltrasoundRegions" not in source and "PixelSpacing" not in source
    ds, seq = sequence(imported["US1_UNCR.dcm"])
    assert ds.info.image_size == (480, 640) and len(seq) == 1 and seq.time_s.tolist() == [0.0]
    assert ds.info.generator["photometric_interpretation"] == "RGB"
    assert ds.info.pixel_spacing_mm == 1.0 and ds.info.generator["pixel_spacing_source"] == "unknown"
    np.testing.assert_allclose(frames_of(seq)[0], luma(source.pixel_array.astype(float)), atol=1.0)
    rgb = source.pixel_array.astype(int)
    coloured = rgb.max(-1) - rgb.min(-1) >= 100  # the power-Doppler overlay and the colour bars
    region = seq.load_region()
    assert coloured.sum() > 10000 and not region[coloured].any()
    assert region[300, 40:600:80].all()  # grey tissue below the Doppler boxes
    assert not region[:100].any() and not region[360:].any()  # the text above and below the image


def test_jpeg2000_decodes_where_a_decoder_is_installed_else_one_line(imported, tmp_path):
    """US1_J2KR (JPEG 2000 lossless, YBR_RCT): the same pixels as US1_UNCR where Pillow or pylibjpeg-openjpeg
    decodes JPEG 2000; otherwise the one-line unsupported error."""
    path = data_file("US1_J2KR.dcm")
    syntax = pydicom.dcmread(path, stop_before_pixels=True).file_meta.TransferSyntaxUID
    assert syntax.name == "JPEG 2000 Image Compression (Lossless Only)"
    if get_decoder(syntax).is_available:
        ds, seq = sequence(import_scan(path, tmp_path / "j2k", progress=False))
        assert ds.info.generator["photometric_interpretation"] == "YBR_RCT"
        np.testing.assert_array_equal(frames_of(seq), frames_of(sequence(imported["US1_UNCR.dcm"])[1]))
    else:
        with pytest.raises(ValueError) as excinfo:
            import_scan(path, tmp_path / "j2k", progress=False)
        one_line_error(excinfo, str(path), "is not supported", "expected")
        assert not (tmp_path / "j2k").exists()


def test_16bit_palette_with_two_bmode_regions(imported, caplog):
    """gdcm-US-ALOKA-16: one 480x640 frame of 16-bit PALETTE COLOR indices, two equal B-mode regions (the first
    is chosen) and a grey bar region inside the first."""
    source = pydicom.dcmread(data_file("gdcm-US-ALOKA-16.dcm"))
    regions = source.SequenceOfUltrasoundRegions
    assert [r.RegionDataType for r in regions] == [1, 1, 13] and source.BitsStored == 16
    ds, seq = sequence(imported["gdcm-US-ALOKA-16.dcm"])
    assert ds.info.image_size == (480, 640) and len(seq) == 1
    assert ds.info.pixel_spacing_mm == pytest.approx(10 * regions[0].PhysicalDeltaX)  # 0.3827 mm
    assert seq.attributes["region_bbox_xyxy"] == [32, 24, 335, 415] and seq.attributes["bits_stored"] == 16
    np.testing.assert_allclose(frames_of(seq)[0], luma(apply_color_lut(source.pixel_array, source) / 256.0), atol=1.0)
    region = seq.load_region()
    assert not region[:, 336:].any()  # the second view
    assert not region[40:104, 32:64].any()  # the grey bar (RegionDataType 13)
    assert region[120:200:20, 100:250:30].all()  # the anechoic bladder: one grey level above the background
    with caplog.at_level("INFO"):
        read_dicom(data_file("gdcm-US-ALOKA-16.dcm"), progress=False)
    assert any("16-bit palette indices, 16-bit palette colours" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("name, photometric, syntax, tolerance", [
    ("SC_ybr_full_uncompressed.dcm", "YBR_FULL", "Explicit VR Little Endian", 2),
    ("SC_ybr_full_422_uncompressed.dcm", "YBR_FULL_422", "Explicit VR Little Endian", 2),
    ("SC_rgb_jpeg_dcmtk.dcm", "YBR_FULL", "JPEG Baseline (Process 1)", 2),
    ("SC_rgb_dcmtk_+eb+cy+np.dcm", "YBR_FULL_422", "JPEG Baseline (Process 1)", 8),
])
def test_ybr_and_jpeg_baseline_give_the_rgb_luma(name, photometric, syntax, tolerance):
    """pydicom's colour test image in YBR (uncompressed and JPEG baseline) gives the luma of its RGB version."""
    reference = read_dicom(data_file("SC_rgb.dcm"), progress=False).frames
    clip = read_dicom(data_file(name), progress=False)
    assert clip.source_facts["photometric_interpretation"] == photometric
    assert clip.source_facts["transfer_syntax"] == syntax
    assert clip.pixel_spacing_mm == (1.0, 1.0) and clip.spacing_source == "PixelSpacing"
    assert len(np.unique(reference)) >= 8  # the test image has colour bars of distinct luma
    assert np.abs(clip.frames.astype(int) - reference).max() <= tolerance


def test_patient_data_is_never_written(imported):
    for name, root in imported.items():
        source = pydicom.dcmread(data_file(name), stop_before_pixels=True)
        secrets = set()
        for tag in IDENTIFYING_TAGS:
            value = str(source.get(tag, "") or "")
            secrets |= {value, *value.split("^")}
        secrets = {s for s in secrets if len(s.strip()) >= 4}  # shorter values ('M', '7') match any text
        assert len(secrets) >= 4, name  # the files do carry patient data
        written = (root / "dataset.json").read_text() + (root / "test" / Path(name).stem / "sequence.json").read_text()
        assert [s for s in secrets if s in written] == [], name
        generator = json.loads((root / "dataset.json").read_text())["generator"]
        assert set(generator) <= GENERATOR_KEYS and generator["source"] == name and generator["name"] == "usflow.import"


# ------------------------------------------------------------------------------------------- crafted DICOM files


def _with_tags(tmp_path, name, **tags) -> Path:
    ds = pydicom.dcmread(data_file(name))
    for key, value in tags.items():
        setattr(ds, key, value)
    out = tmp_path / f"with_{'_'.join(tags)}.dcm"
    ds.save_as(out)
    return out


@pytest.mark.parametrize("tags, expected", [
    ({"FrameTime": 35.7}, ("FrameTime", [0.0, 0.0357])),
    ({"FrameTimeVector": [0, 40]}, ("FrameTimeVector", [0.0, 0.04])),
    ({"CineRate": 28}, ("CineRate", [0.0, 1 / 28])),
    ({"RecommendedDisplayFrameRate": 20}, ("RecommendedDisplayFrameRate", [0.0, 0.05])),
])
def test_frame_time_tags(tmp_path, tags, expected):
    clip = read_dicom(_with_tags(tmp_path, "OBXXXX1A_2frame.dcm", **tags), progress=False)
    assert clip.time_source == expected[0]
    np.testing.assert_allclose(clip.time_s, expected[1])


def test_pixel_spacing_falls_back_to_pixel_spacing(tmp_path):
    ds = pydicom.dcmread(data_file("OBXXXX1A_2frame.dcm"))
    del ds.SequenceOfUltrasoundRegions
    ds.PixelSpacing = [0.3, 0.2]  # row spacing (y), column spacing (x)
    ds.save_as(tmp_path / "ps.dcm")
    clip = read_dicom(tmp_path / "ps.dcm", progress=False)
    assert clip.pixel_spacing_mm == (0.2, 0.3) and clip.spacing_source == "PixelSpacing" and clip.bbox is None


def _monochrome(path: Path, pixels: np.ndarray, photometric: str) -> Path:
    """A minimal uncompressed multi-frame ultrasound file ``(N, H, W)``."""
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, UltrasoundMultiFrameImageStorage, generate_uid

    ds = Dataset()
    ds.file_meta = FileMetaDataset()
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds.file_meta.MediaStorageSOPClassUID = ds.SOPClassUID = UltrasoundMultiFrameImageStorage
    ds.file_meta.MediaStorageSOPInstanceUID = ds.SOPInstanceUID = generate_uid()
    ds.Modality, ds.PhotometricInterpretation, ds.SamplesPerPixel = "US", photometric, 1
    ds.NumberOfFrames, ds.Rows, ds.Columns = pixels.shape
    ds.BitsAllocated = ds.BitsStored = 8 * pixels.dtype.itemsize
    ds.HighBit, ds.PixelRepresentation, ds.FrameTime = ds.BitsStored - 1, 0, 50.0
    ds.PixelData = pixels.tobytes()
    ds.save_as(path, enforce_file_format=True)
    return path


def test_monochrome1_is_inverted_and_16_bit_is_scaled(tmp_path, caplog):
    pixels = (np.arange(2 * 4 * 6).reshape(2, 4, 6) * 5).astype(np.uint8)
    clip = read_dicom(_monochrome(tmp_path / "m1.dcm", pixels, "MONOCHROME1"), progress=False)
    np.testing.assert_array_equal(clip.frames, 255 - pixels)
    np.testing.assert_allclose(clip.time_s, [0.0, 0.05])
    with caplog.at_level("INFO"):
        clip = read_dicom(_monochrome(tmp_path / "m16.dcm", pixels.astype(np.uint16) * 40 + 1000, "MONOCHROME2"),
                          progress=False)
    np.testing.assert_array_equal(clip.frames, np.rint(pixels / pixels.max() * 255).astype(np.uint8))
    assert any("16-bit" in r.getMessage() and "[1000, 10400]" in r.getMessage() for r in caplog.records)


# ------------------------------------------------------------------------------------------- video and force log


def _video(path: Path, n: int = 12, fps: float = 15.0) -> Path:
    """An MJPG avi ``n`` frames 64x80: changing grey tissue in rows 8-55, cols 4-75, with a red overlay
    (rows 16-31, cols 48-63) and a static white label (rows 32-47, cols 16-47) burned in; blocks on JPEG's grid."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (80, 64))
    assert writer.isOpened()
    rng = np.random.default_rng(0)
    for _ in range(n):
        frame = np.zeros((64, 80, 3), np.uint8)
        frame[8:56, 4:76] = rng.integers(40, 200, (48, 72, 1), dtype=np.uint8)
        frame[16:32, 48:64] = (0, 0, 255)  # BGR red
        frame[32:48, 16:48] = 255
        writer.write(frame)
    writer.release()
    return path


def test_video_imports_frames_fps_and_region(tmp_path):
    ds, seq = sequence(import_scan(_video(tmp_path / "probe.avi"), tmp_path / "video", progress=False))
    assert len(seq) == 12 and ds.info.image_size == (64, 80) and ds.info.kind == "clip"
    np.testing.assert_allclose(np.diff(seq.time_s), 1 / 15, atol=1e-5)  # meta.csv keeps 6 significant digits
    assert seq.attributes["frame_rate_hz"] == 15.0 and ds.info.generator["codec"] == "MJPG"
    assert ds.info.pixel_spacing_mm == 1.0 and ds.info.generator["pixel_spacing_source"] == "unknown"
    region = seq.load_region()
    assert region.shape == (64, 80)
    assert region[10:14, 6:74].all() and not region[:6].any() and not region[58:].any()
    assert not region[18:30, 50:62].any()  # the red overlay
    assert not region[34:46, 18:46].any()  # the static white label
    frames = frames_of(seq)
    assert frames[:, 36:44, 20:44].min() >= 250 and np.ptp(frames[:, 10:14, 6:40], axis=0).min() > 0


def test_blank_outside_region(tmp_path):
    video = _video(tmp_path / "v.avi", n=3)
    _, plain = sequence(import_scan(video, tmp_path / "plain", progress=False))
    _, blank = sequence(import_scan(video, tmp_path / "blank", blank_outside_region=True, progress=False))
    region, before, after = blank.load_region(), frames_of(plain), frames_of(blank)
    assert before[:, ~region].max() >= 250 and after[:, ~region].max() == 0  # the white label is gone
    np.testing.assert_array_equal(after[:, region], before[:, region])


def test_pixel_spacing_override(tmp_path):
    ds, _ = sequence(import_scan(_video(tmp_path / "v.avi", n=3), tmp_path / "out", pixel_spacing_mm=0.2,
                                 progress=False))
    assert ds.info.pixel_spacing_mm == 0.2 and ds.info.generator["pixel_spacing_source"] == "override"


def _force_log(path: Path, rows) -> Path:
    path.write_text("time_s,force_n\n" + "".join(f"{t},{f}\n" for t, f in rows))
    return path


LOG = [(10.0, 2.0), (10.2, 4.0), (10.5, 10.0), (11.0, 6.0)]  # the force sensor's own clock


def test_force_log_aligned_with_a_clock_offset(tmp_path):
    log = _force_log(tmp_path / "ft.csv", LOG)
    root = import_scan(_video(tmp_path / "v.avi"), tmp_path / "palp", force_log=log, force_clock_offset_s=-10.0,
                       progress=False)
    ds, seq = sequence(root)
    assert ds.info.kind == "palpation" and ds.info.has_forces
    t = np.arange(12) / 15
    expected = np.interp(t, [0.0, 0.2, 0.5, 1.0], [2.0, 4.0, 10.0, 6.0])
    np.testing.assert_allclose(seq.require_forces(), expected, atol=1e-5)
    assert seq.force_n[3] == pytest.approx(4.0) and seq.force_n[6] == pytest.approx(8.0)  # t = 0.2 s, 0.4 s
    assert seq.attributes["force_log"] == "ft.csv" and seq.attributes["n_frames_dropped"] == 0


def test_a_log_below_zero_off_the_skin_is_read_as_no_force(tmp_path, caplog):
    log = _force_log(tmp_path / "ft.csv", [(10.0, -0.3), (10.2, 4.0), (10.5, 10.0), (11.0, -0.1)])
    with caplog.at_level(logging.WARNING):
        root = import_scan(_video(tmp_path / "v.avi"), tmp_path / "palp", force_log=log, force_clock_offset_s=-10.0,
                           progress=False)
    _, seq = sequence(root)  # readable: the format refuses negative forces
    assert seq.force_n.min() >= 0 and seq.force_n[0] == 0.0
    assert "2 of 4 samples below 0 N (min -0.3 N) read as 0 N" in caplog.text


def test_frames_outside_the_log_are_an_error_or_dropped(tmp_path):
    video, log = _video(tmp_path / "v.avi"), _force_log(tmp_path / "ft.csv", LOG)
    with pytest.raises(ValueError) as excinfo:  # the log covers 0.0-0.7 s, the last frame is at 0.733 s
        import_scan(video, tmp_path / "a", force_log=log, force_clock_offset_s=-10.3, progress=False)
    one_line_error(excinfo, f"force_log={log}", "1 of 12 frames (frame 11", "outside the log's span [-0.3, 0.7] s",
                   "force_log_outside=drop")
    assert not (tmp_path / "a").exists() and not (tmp_path / "a.partial").exists()
    ds, seq = sequence(import_scan(video, tmp_path / "b", force_log=log, force_clock_offset_s=-10.3,
                                   force_log_outside="drop", progress=False))
    assert len(seq) == 11 and seq.attributes["source_frames"] == [0, 10] and seq.attributes["n_frames_dropped"] == 1
    np.testing.assert_allclose(seq.force_n, np.interp(np.arange(11) / 15, [-0.3, -0.1, 0.2, 0.7], [2, 4, 10, 6]),
                               atol=1e-5)


def test_a_clip_is_refused_by_force_indexed_data(tmp_path):
    from usflow.data.datasets import ForcePairDataset, PairSpec

    ds, seq = sequence(import_scan(_video(tmp_path / "v.avi", n=3), tmp_path / "clip", progress=False))
    assert ds.info.kind == "clip" and seq.force_n is None and seq.time_s is not None
    with pytest.raises(DatasetFormatError, match=r"clip/test/v/meta\.csv: has no force_n \(a force-free sequence kind\)"):
        ForcePairDataset(ds.split("test"), PairSpec())


# ------------------------------------------------------------------------------------------- user mistakes


def _mpeg4_in_dicom(path: Path) -> Path:
    """US1_UNCR relabelled as MPEG-4 video in DICOM, a transfer syntax pydicom has no decoder for."""
    from pydicom.encaps import encapsulate
    from pydicom.uid import MPEG4HP41

    ds = pydicom.dcmread(data_file("US1_UNCR.dcm"))
    ds.file_meta.TransferSyntaxUID = MPEG4HP41
    ds.PixelData = encapsulate([b"\x00\x00\x01" * 64])
    ds["PixelData"].VR = "OB"
    ds.save_as(path, enforce_file_format=True)
    return path


@pytest.mark.parametrize("case", ["text", "fake_video", "rtplan", "mpeg4", "missing"])
def test_unreadable_files_are_one_line_errors(tmp_path, case):
    src, fragments = {
        "text": (tmp_path / "notes.txt", ["not a DICOM file", "expected a DICOM image or cine loop"]),
        "fake_video": (tmp_path / "clip.mp4", ["OpenCV cannot open it as a video", "expected a video file"]),
        "rtplan": (data_file("rtplan.dcm"), ["a DICOM file without pixel data (RT Plan Storage", "expected an ultrasound"]),
        "mpeg4": (None, ["transfer syntax MPEG-4 AVC/H.264 High Profile / Level 4.1", "is not supported", "expected"]),
        "missing": (tmp_path / "absent.dcm", ["no such file"]),
    }[case]
    if case in ("text", "fake_video"):
        src.write_text("not an image\n")
    if case == "mpeg4":
        src = _mpeg4_in_dicom(tmp_path / "mpeg4.dcm")
    with pytest.raises(ValueError) as excinfo:
        import_scan(src, tmp_path / "out", progress=False)
    one_line_error(excinfo, str(src), *fragments)
    assert excinfo.value.__suppress_context__ or excinfo.value.__context__ is None  # no library traceback
    assert not (tmp_path / "out").exists()


def test_a_force_log_needs_frame_times(tmp_path):
    log = _force_log(tmp_path / "ft.csv", [(0.0, 1.0), (5.0, 2.0)])
    with pytest.raises(ValueError) as excinfo:
        import_scan(data_file("OBXXXX1A_2frame.dcm"), tmp_path / "out", force_log=log, progress=False)
    one_line_error(excinfo, "OBXXXX1A_2frame.dcm: states no frame time", "give frame_rate_hz=")
    root = import_scan(data_file("OBXXXX1A_2frame.dcm"), tmp_path / "out", force_log=log, frame_rate_hz=2.0,
                       progress=False)
    np.testing.assert_allclose(sequence(root)[1].force_n, [1.0, 1.1])  # frames at 0 and 0.5 s


@pytest.mark.parametrize("text, fragment", [
    ("t,f\n0,1\n1,2\n", "missing column(s) time_s, force_n"),
    ("time_s,force_n\n0,1\n0,2\n", "line 3: time_s=0 does not increase"),
    ("time_s,force_n\n0,1\n1,n/a\n", "line 3: time_s='1', force_n='n/a': expected numbers"),
])
def test_a_bad_force_log_is_one_line_before_decoding(tmp_path, text, fragment):
    (tmp_path / "ft.csv").write_text(text)
    with pytest.raises(ValueError) as excinfo:
        import_scan(tmp_path / "never_read.avi", tmp_path / "out", force_log=tmp_path / "ft.csv", progress=False)
    one_line_error(excinfo, f"force_log={tmp_path / 'ft.csv'}", fragment)


def test_a_non_empty_out_dir_is_never_written(tmp_path):
    out = tmp_path / "existing"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(FileExistsError) as excinfo:
        import_scan(_video(tmp_path / "v.avi", n=2), out, progress=False)
    one_line_error(excinfo, f"out_dir={out}", "not empty")
    assert [p.name for p in out.iterdir()] == ["keep.txt"] and (out / "keep.txt").read_text() == "mine"
    assert not (tmp_path / "existing.partial").exists()


# ------------------------------------------------------------------------------------------- the entry point


def test_import_entry_point_config(tmp_path):
    from hydra import compose, initialize_config_dir

    from usflow.cli.importing import import_file

    video, log = _video(tmp_path / "scan.avi", n=4), _force_log(tmp_path / "ft.csv", [(0.0, 2.0), (1.0, 12.0)])
    with initialize_config_dir(config_dir=str(ROOT / "configs"), version_base="1.3"):
        cfg = compose(config_name="import", overrides=[f"src={video}", f"out_dir={tmp_path / 'ds'}", f"force_log={log}",
                                                       "split=train", "name=subject01", "progress=false"])
    ds = read_dataset(import_file(cfg))
    (seq,) = ds.split("train")
    assert seq.name == "subject01" and ds.info.kind == "palpation"
    np.testing.assert_allclose(seq.force_n, 2.0 + 10.0 * np.arange(4) / 15, atol=1e-5)
    assert (ROOT / "import.py").is_file()
