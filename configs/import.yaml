# python import.py src=FILE out_dir=DIR [force_log=CSV] [force_clock_offset_s=0.0] [split=test] [name=NAME]
#   one DICOM image / cine loop (pydicom) or one video (OpenCV: mp4, avi, ...) as a usflow dataset:
#   dataset.json + <split>/<name>/ (frames/, meta.csv, region.png, sequence.json); data/README.md, "Importing"
# With force_log the dataset is a palpation (force_n per frame); without it a force-free clip.
defaults:
  - _self_
  - paths: default
  - hydra: default

task_name: import
src: ???                    # the DICOM file or video
out_dir: ???                # a new (or empty) folder; a non-empty one is never written into
split: test                 # train | val | test
name: null                  # the sequence's folder name (null: the file's stem)
format: auto                # auto (a video by its suffix: .mp4, .avi, ...; anything else as DICOM) | dicom | video
force_log: null             # CSV with columns time_s,force_n (s, N), interpolated linearly at each frame's time
force_clock_offset_s: 0.0   # added to the log's times: t_frame = t_log + offset (frames count from the first, 0 s)
force_log_outside: error    # frames outside the log's time span: error (one line) | drop (left out of the import)
pixel_spacing_mm: null      # overrides the file's spacing (a video has none: null records a 1.0 mm placeholder)
frame_rate_hz: null         # overrides the file's frame timing (FrameTime, FrameTimeVector, CineRate; a video's fps)
blank_outside_region: false # true: pixels outside the imaging region set to 0 (removes burned-in text from frames)
progress: true              # tqdm bars over the frames
region:                     # the imaging-region mask (region.png); thresholds on the 0..255 scale
  noise_level: 0            # a pixel is image if brighter than the background + this in some frame (then: the largest
                            #   part, holes filled); raise it (e.g. 4) for lossy files whose black background is noisy
  dark_level: 8             # the background: the most common value <= this on the B-mode box's border
  saturation_level: 48      # colour saturation max(R,G,B)-min(R,G,B) that marks an overlay when in every frame
  bright_level: 160         # a pixel never changing across a (changing) clip and at least this bright is text
  static_tolerance: 2       # "never changing": its range over the frames at most this
  grow_px: 1                # annotations grown by this many pixels (their anti-aliased edges)
