"""The cameras' room: off-screen rendering, the top camera's image-to-robot calibration and the
realism of the images (a profile; the sensor; the scene's lights and appearance).
"""
