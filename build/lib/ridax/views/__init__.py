"""Pictures: learning curves and comparisons (:mod:`.plots`), playback GIFs (:mod:`.playback`)."""
