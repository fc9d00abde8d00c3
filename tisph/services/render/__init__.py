"""Offscreen rendering of particle fields: SPH-interpolated images drawn by a Taichi kernel,
colour maps, annotated frames, H.264 movies, the Figure-6 panel and the HTML run report.

Nothing here needs a display or Vulkan: images are computed in Taichi kernels on the CPU,
annotated with OpenCV and encoded with the ffmpeg binary bundled by ``imageio-ffmpeg``.
"""
