<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="damped_joint" guid="{5b0e3c2a-8d1f-4c6e-9a57-0d2f3e4b6a71}"
  description="A damped rotary joint, J dw/dt + b w = tau (ardoise's test FMU)" generationTool="ardoise tests/fmu"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="damped_joint" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="angle" valueReference="0" causality="output" variability="continuous" initial="exact"
      description="joint angle [rad]"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="velocity" valueReference="1" causality="output" variability="continuous" initial="exact"
      description="joint velocity [rad/s]"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="torque" valueReference="2" causality="input" variability="continuous"
      description="applied torque [N m]"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="inertia" valueReference="3" causality="parameter" variability="fixed" initial="exact"
      description="J [kg m2]"><Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="damping" valueReference="4" causality="parameter" variability="fixed" initial="exact"
      description="b [N m s/rad]"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="5" causality="parameter" variability="fixed" initial="exact"
      description="the doStep reaching this time fails [s]; negative: never"><Real start="-1.0"/></ScalarVariable>
    <ScalarVariable name="crash_at" valueReference="6" causality="parameter" variability="fixed" initial="exact"
      description="the doStep reaching this time crashes the process [s]; negative: never"><Real start="-1.0"/></ScalarVariable>
    <ScalarVariable name="substeps" valueReference="7" causality="parameter" variability="fixed" initial="exact"
      description="exact integration steps per doStep"><Integer start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
