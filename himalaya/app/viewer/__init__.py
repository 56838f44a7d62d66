"""The interactive viewer: window and swapchain, free camera, ImGui panels, live reload."""
