# The default marker set of `nmsk import` (docs/recording.md): the right side of the
# body in the sagittal plane, and three or more markers fixed to the deck.
name: default
# Every marker of the set must be in the recording (a channel map may rename them).
markers: [RASI, RPSI, RGTR, RKNE, RANK, RHEE, RMT5, RACR]
# Lower -> upper end of each link; its angle is taken from the vertical, forward tilt
# positive (docs/model.md section 0).
segments:
  shank: [RANK, RKNE]
  thigh: [RKNE, RGTR]
  hat: [RGTR, RACR]
# Heel -> toe line of the foot, which stands on the deck: its rotation relative to the
# deck is reported (it should stay near zero).
foot: [RHEE, RMT5]
# The deck point under this marker (at the reference frame) carries the ankle: the
# trial's platform_x, platform_y are its displacement.
ankle: RANK
# The deck's markers: a list of labels, or "DECK*" for every DECK<number> in the file
# (at least three, not on one line).
deck: "DECK*"
# Marker pairs on one bone: how far their distance varies is reported (skin motion).
distances:
  - [RANK, RKNE]
  - [RKNE, RGTR]
  - [RGTR, RACR]
  - [RHEE, RMT5]
  - [RASI, RPSI]
