"""The renderer: views, sampling, integration (rpict/rtrace)."""
