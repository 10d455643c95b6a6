package CombiTimeTableFixture "A CombiTimeTable as the MSL declares it, its table read from a file in the MSL text format"
  type Smoothness = enumeration(LinearSegments, ContinuousDerivative, ConstantSegments, MonotoneContinuousDerivative1, MonotoneContinuousDerivative2, ModifiedContinuousDerivative);
  type Extrapolation = enumeration(HoldLastPoint, LastTwoPoints, Periodic, NoExtrapolation);
  type TimeEvents = enumeration(Always, AtDiscontinuities, NoTimeEvents);

  class ExternalCombiTimeTable
    extends ExternalObject;
    function constructor
      input String tableName;
      input String fileName;
      input Real table[:, :];
      input Real startTime;
      input Integer columns[:];
      input Smoothness smoothness;
      input Extrapolation extrapolation;
      input Real shiftTime = 0.0;
      input TimeEvents timeEvents = TimeEvents.Always;
      input Boolean verboseRead = true;
      input String delimiter = ",";
      input Integer nHeaderLines = 0;
      output ExternalCombiTimeTable externalCombiTimeTable;
    external "C" externalCombiTimeTable = ModelicaStandardTables_CombiTimeTable_init3(fileName, tableName, table, size(table, 1), size(table, 2), startTime, columns, size(columns, 1), smoothness, extrapolation, shiftTime, timeEvents, verboseRead, delimiter, nHeaderLines);
    end constructor;

    function destructor
      input ExternalCombiTimeTable externalCombiTimeTable;
    external "C" ModelicaStandardTables_CombiTimeTable_close(externalCombiTimeTable);
    end destructor;
  end ExternalCombiTimeTable;

  pure function getTimeTableValue
    input ExternalCombiTimeTable tableID;
    input Integer icol;
    input Real timeIn;
    discrete input Real nextTimeEvent;
    discrete input Real pre_nextTimeEvent;
    output Real y;
  external "C" y = ModelicaStandardTables_CombiTimeTable_getValue(tableID, icol, timeIn, nextTimeEvent, pre_nextTimeEvent);
  end getTimeTableValue;

  pure function getNextTimeEvent
    input ExternalCombiTimeTable tableID;
    input Real timeIn;
    output Real nextTimeEvent;
  external "C" nextTimeEvent = ModelicaStandardTables_CombiTimeTable_nextTimeEvent(tableID, timeIn);
  end getNextTimeEvent;

  pure function getTimeTableTmax
    input ExternalCombiTimeTable tableID;
    output Real timeMax;
  external "C" timeMax = ModelicaStandardTables_CombiTimeTable_maximumTime(tableID);
  end getTimeTableTmax;

  block Table
    parameter Real table[:, :] = fill(0.0, 0, 2);
    parameter Smoothness smoothness = Smoothness.LinearSegments;
    parameter Extrapolation extrapolation = Extrapolation.LastTwoPoints;
    parameter Boolean tableOnFile = false;
    parameter String tableName = "NoName";
    parameter String fileName = "NoName";
    final parameter Real t_max = getTimeTableTmax(tableID);
    output Real y;
  protected
    parameter ExternalCombiTimeTable tableID = ExternalCombiTimeTable(
      if tableOnFile then tableName else "NoName",
      if tableOnFile and fileName <> "NoName" then fileName else "NoName",
      table, 0.0, {2}, smoothness, extrapolation, 0.0, TimeEvents.Always, false);
    discrete Real nextTimeEvent(start = 0, fixed = true);
  equation
    when {time >= pre(nextTimeEvent), initial()} then
      nextTimeEvent = getNextTimeEvent(tableID, time);
    end when;
    y = getTimeTableValue(tableID, 1, time, nextTimeEvent, pre(nextTimeEvent));
  end Table;

end CombiTimeTableFixture;

model CombiTimeTableFile "A CombiTimeTable whose table is the matrix tab1 of combi-time-table-file.txt"
  CombiTimeTableFixture.Table tab(tableOnFile = true, tableName = "tab1", fileName = "combi-time-table-file.txt");
  Real x(start = 0, fixed = true) "integral of the table";
equation
  der(x) = tab.y;
end CombiTimeTableFile;
