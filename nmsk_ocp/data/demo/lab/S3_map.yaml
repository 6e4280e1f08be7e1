# Channel map of the synthetic lab recording: the model's muscles -> analog labels,
# marker-set names -> point labels (docs/recording.md).
emg:
  GLU: "Glut_max.EMG1"
  RF: "Rect_fem.EMG2"
  VAS: "Vast_lat.EMG3"
  BF: "Biceps_fem.EMG4"
  TA: "Tib_ant.EMG5"
  GAS: "Gastroc_med.EMG6"
  SOL: "Soleus.EMG7"
markers:
  RASI: "S3:RASI"
  RPSI: "S3:RPSI"
  RGTR: "S3:RGTR"
  RKNE: "S3:RKNE"
  RANK: "S3:RANK"
  RHEE: "S3:RHEE"
  RMT5: "S3:RMT5"
  RACR: "S3:RACR"
deck_markers: [DECK1, DECK2, DECK3, DECK4]
