# The pipeline. Every stage runs one Hydra script; its values come from params.yaml
# (through conf/params.yaml), so `params:` below lists exactly the keys each stage reads
# and `dvc repro` reruns the stages whose params or deps changed.
stages:
  download:
    cmd: python src/download.py
    deps:
      - src/download.py
      - src/trajsynth/data/sources.py
      - src/trajsynth/data/synthetic.py
      - src/trajsynth/data/raw_writer.py
      - src/trajsynth/data/download.py
      - src/trajsynth/data/dme_npy.py
      - conf/download.yaml
      - conf/config.yaml
      - conf/data
      - conf/profile
    params:
      - defaults
      - seed
      - data
    outs:
      - data/raw

  preprocess:
    cmd: python src/preprocess.py
    deps:
      - data/raw
      - src/preprocess.py
      - src/trajsynth/data/sources.py
      - src/trajsynth/data/raw_reader.py
      - src/trajsynth/data/dme_npy.py
      - src/trajsynth/data/preprocess.py
      - src/trajsynth/data/resample.py
      - src/trajsynth/data/features.py
      - src/trajsynth/data/offsets.py
      - src/trajsynth/data/splits.py
      - src/trajsynth/data/processed.py
      - conf/preprocess.yaml
      - conf/config.yaml
      - conf/data
      - conf/profile
    params:
      - defaults
      - seed
      - data.strict
      - data.test_fraction
      - preprocess
    outs:
      - data/processed
    metrics:
      - reports/metrics/data_card.json:
          cache: false
