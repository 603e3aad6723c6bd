"""``holoscene rescore DET.json --model model.json --out DET2.json``: re-weight one frame's detections by
the context model (classes the model does not know pass through unchanged and are reported)."""
from __future__ import annotations

from pathlib import Path


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().replace("x", ",").split(",")
    if len(parts) != 2 or not all(p.strip().isdigit() and int(p) > 0 for p in parts):
        raise ValueError(f"--image-size must be W,H (pixels > 0), got {text!r}")
    return int(parts[0]), int(parts[1])


def register(sub) -> None:
    p = sub.add_parser("rescore", help="re-weight detections by the context model",
                       description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("detections", metavar="DET.json", help="detections of one frame (list of category, score, box)")
    p.add_argument("--model", required=True, metavar="MODEL.json", help="context model (holoscene learn-context)")
    p.add_argument("--out", required=True, metavar="DET2.json", help="rescored detections")
    p.add_argument("--image-size", default=None, metavar="W,H", help="image size (default: the model's)")
    p.add_argument("--seed", type=int, default=None, help="seed of the particle sampling (default: the model's)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..context.model import ContextModel
    from ..detect.detection import read_detections, write_detections

    model = ContextModel.load(args.model)
    dets = read_detections(args.detections)
    res = model.infer(dets, _size(args.image_size) if args.image_size else None, seed=args.seed)
    write_detections(Path(args.out), res.detections)
    print(f"rescore: {len(dets)} detections -> {args.out}")
    if res.proposals:
        print(f"  {len(res.proposals)} context proposal(s) (source 'context'): "
              + "; ".join(w["reason"] for w in res.proposals))
    if res.unknown:
        print(f"  passed through unchanged (unknown to the model): {', '.join(res.unknown)}")
    for c, box in sorted(res.configuration.items()):
        print(f"  root configuration {c}: [{', '.join(f'{v:.1f}' for v in box)}]")
    return 0
