"""Learning from the arm: CAN-log collection (collect), training sets
(dataset) and the reference rigid-body model (twolink) they are checked
against."""
