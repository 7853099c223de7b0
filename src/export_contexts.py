"""Stage `export_contexts`: every pair's DME embedding and every demonstration's start pose,
with each pair's expert and nearest-neighbour demonstration (data/contexts/, see
trajsynth.data.contexts for the table layout).
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage


@hydra.main(config_path="../conf", config_name="export_contexts", version_base="1.3")
def main(cfg: DictConfig) -> float:
    model_path = Path(cfg.paths.models) / "encoder" / "encoder.pt"
    dtw_path = Path(cfg.paths.dtw) / "dtw_mt.npz"
    with run_stage(cfg, inputs=[cfg.paths.processed, model_path], use_torch=True) as (c, run):
        import numpy as np

        from trajsynth.data.processed import ProcessedDataset
        from trajsynth.workflows.encoder import load_encoder, run_export_contexts

        with np.load(dtw_path, allow_pickle=False) as z:
            dtw = z["dtw"]
        ctx = run_export_contexts(ProcessedDataset.load(c.paths.processed), load_encoder(model_path), dtw)
        ctx.save(c.paths.contexts)
        run.log_metrics({"n_pairs": len(ctx.pairs), "n_demos": len(ctx.demos),
                         "embedding_dim": len(ctx.embedding_columns)})
        print(f"[export_contexts] {len(ctx.pairs)} pairs x {len(ctx.embedding_columns)} -> {c.paths.contexts}")
    return float(len(ctx.pairs))


if __name__ == "__main__":
    main()
