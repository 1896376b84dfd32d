/**:
	ros__parameters: {}
