# Table I of Prakash, Mohanta and Behera: ANTC mean and ± (the paper says
# "mean and variance"; we read the ± figure as a standard deviation) over 10
# trials, for the four cases of its section V-D.
cases: [regulation, regulation_obstacle, tracking_slow, tracking_fast]
methods:
  rrt_kdl:  {label: "RRT + KDL", mean: [880, 3649, 93, 116], spread: [20.4, 85.27, 4.85, 7.54]}
  svf_clik: {label: "SVF CLIK", mean: [675, 2816, 82, 98], spread: [17.2, 55.75, 2.4, 3.58]}
  stomp:    {label: "STOMP", mean: [572, 2337, 70, 87], spread: [14.3, 40.97, 1.9751, 2.17]}
  rnn:      {label: "RNN (KKT)", mean: [525, 1669, 61, 71], spread: [6.2, 35.5, 1.5, 1.64]}
  adp:      {label: "ADP", mean: [250, 780, 47, 55], spread: [2, 15.25, 1.05, 1.27]}
  hjb:      {label: "Proposed HJB", mean: [225, 450, 35, 42], spread: [1.5, 9.77, 0.5, 0.59]}
