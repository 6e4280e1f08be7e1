# Where `nmsk animate` draws each muscle: a straight line from its origin to its
# insertion, for the picture only. The model's musculotendon lengths and moment
# arms come from Menegaldo's polynomials (menegaldo_geometry.yaml); the length of
# a line drawn from this table is NOT the model's LMT.
#
# A point is given on a segment:
#   segment: shank (ankle -> knee), thigh (knee -> hip), hat (hip -> head), or
#            foot (heel -> toe, along the deck)
#   along:   fraction of the segment's length from its first end (may be a little
#            below 0 or above 1: a point beyond the joint)
#   offset:  perpendicular distance as a fraction of the segment's length,
#            positive toward the front of the body (shank, thigh, HAT) or upward
#            (foot)
# The segment end points come from the model's `points` Function (knee, hip,
# head) and the deck (ankle); the foot is drawn below the ankle on the deck.
foot:
  length: 0.152        # foot length / body height (Winter)
  height: 0.039        # ankle height above the sole / body height (Winter)
  heel: 0.25           # ankle's distance from the heel / foot length
muscles:
  GLU:   # gluteus maximus: posterior pelvis -> gluteal tuberosity of the femur
    origin:    {segment: hat, along: 0.10, offset: -0.20}
    insertion: {segment: thigh, along: 0.78, offset: -0.10}
  RF:    # rectus femoris: anterior inferior iliac spine -> tibial tuberosity (over the patella)
    origin:    {segment: hat, along: 0.06, offset: 0.14}
    insertion: {segment: shank, along: 0.92, offset: 0.12}
  VAS:   # vasti: femoral shaft -> tibial tuberosity
    origin:    {segment: thigh, along: 0.70, offset: 0.08}
    insertion: {segment: shank, along: 0.90, offset: 0.10}
  BF:    # biceps femoris long head: ischial tuberosity -> fibular head
    origin:    {segment: hat, along: -0.02, offset: -0.14}
    insertion: {segment: shank, along: 0.90, offset: -0.10}
  TA:    # tibialis anterior: lateral tibia -> medial cuneiform
    origin:    {segment: shank, along: 0.72, offset: 0.10}
    insertion: {segment: foot, along: 0.50, offset: 0.30}
  GAS:   # gastrocnemius: femoral condyles -> calcaneus
    origin:    {segment: thigh, along: 0.06, offset: -0.09}
    insertion: {segment: foot, along: 0.02, offset: 0.25}
  SOL:   # soleus: posterior tibia and fibula -> calcaneus
    origin:    {segment: shank, along: 0.68, offset: -0.09}
    insertion: {segment: foot, along: 0.04, offset: 0.22}
