"""Files: the resumable sweep store (:mod:`.store`), checkpoints (:mod:`.checkpoint`),
telemetry recordings (:mod:`.telemetry`) and atomic writes (:mod:`.files`)."""
