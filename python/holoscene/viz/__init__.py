"""Visualisation of holoscene results as RGB images (HxWx3 uint8): disparity colour maps, error maps against
ground truth, v-disparity plots with the fitted ground line, label and detection overlays, stixels coloured by
depth; ``save_image`` writes them."""
from .colormap import colorize_disparity, error_map, label_overlay
from .detections import category_color, draw_detections
from .image import save_image
from .stixels import stixel_overlay
from .vdisparity import v_disparity_image

__all__ = ["colorize_disparity", "error_map", "label_overlay", "save_image", "stixel_overlay", "v_disparity_image",
           "draw_detections", "category_color"]
