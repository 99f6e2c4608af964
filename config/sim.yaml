# plumb config for `plumbd --demo`: the built-in simulator runs the VLP-16 rig, so the demo uses
# what replaying its bags uses (vlp16.yaml: ground truth topic, exact extrinsic).
include: vlp16.yaml                # the simulator runs the VLP-16 rig
