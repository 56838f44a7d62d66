"""Passes the viewer composes into a pipeline: the ImGui overlay and the image picker's
visualisation of any graph image."""

# one line per pass module (the redundant alias marks a re-export, so no shared __all__)
from himalaya.passes.ui import image_view as image_view
from himalaya.passes.ui import imgui_overlay as imgui_overlay
