data:
  min_size: 24
  max_occluded: 0.3
  max_truncated: 0.3
  random_negatives: 6
  max_negative_overlap: 0.2
  frame_step: 1
  seed: 0
classifier:
  vocabulary_size: 150
  descriptor: sift
  crop_size: 64
  grid_step: 4
  patch_size: 16
  pyramid_levels: 2
  max_kmeans_descriptors: 20000
  kmeans_iterations: 30
  kmeans_attempts: 1
  svm_kernel: linear
  svm_c: 10.0
  svm_gamma: 1.0
  svm_auto: false
  score_scale: 2.0
  seed: 0
validation_every: 5
