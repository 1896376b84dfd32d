- /**:
    ros__parameters: {}
