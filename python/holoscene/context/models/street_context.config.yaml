structure: alg41
quantiles:
- 0.02
- 0.98
particles: 100
votes: 8
sigma:
- 0.02
- 0.02
- 0.1
- 0.1
exact: false
proposals: 400
outlier: 0.2
context_weight: 0.5
geometry: true
containment: true
refine_boxes: true
split_boxes: true
propose: true
propose_per_class: 4
propose_more_places: false
evidence_context: false
evidence_boxes: false
seed: 0
