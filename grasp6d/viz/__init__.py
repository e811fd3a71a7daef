"""Pictures, headless: grasps, depth images, training samples and plans (`figures`), and replays
of one simulated grasp as a GIF or a strip of frames (`animation`)."""
